"""The offline planner: deterministic rules over the scene description and the attempt history.

No network, no randomness, no benchmark names: it reads only ``observation.description`` (a
:class:`~adaptpnp.contracts.SceneDescription`) and the history of earlier attempts, as a VLM would
read the prompt. One module per concept, each importing only the ones listed before it:

- :mod:`.footprints`: the rectangles static fixtures cover on the table.
- :mod:`.scene_facts`: :class:`~.scene_facts.Scene`, the facts the rules read off a description.
- :mod:`.strategies`: the ways of solving a task, each a plan builder for a scene.
- :mod:`.replanning`: which strategies to try next after an error, read off the attempt history.
- :mod:`.task_planner`: the plan skeleton and its chain-of-thought reasoning.
- :mod:`.reflector`: the cause of a failed step and advice for the replan.
- :mod:`.selector`: which of the twin's sub-goal candidates a step executes.
- :mod:`.grounding`: region reasoning and 2D grounding of place words.
- :mod:`.backend`: :class:`~.backend.OfflineBackend`, which answers with them.

``docs/planner.md`` describes the strategies and rules.
"""
