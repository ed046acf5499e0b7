"""The digital twin service: sub-goal pose sampling, settling, feasibility, ranking and visual prompts.

Domain modules, each importing only modules listed before it:

- :mod:`~services.twin.types`: the twin's error, the settle thresholds, a candidate placement, the outcome of a
  candidate and the results of a chunk and of a whole request.
- :mod:`~services.twin.scene`: the table's bounds, the fixtures' footprints, the supports under a point, the
  objects' current poses.
- :mod:`~services.twin.validation`: a request checked before any candidate is generated.
- :mod:`~services.twin.candidates`: what the generators share: the heading convention, each candidate's seeded
  stream, the resting height, the heading sampled around.
- The candidate generators: :mod:`~services.twin.se2_sampler` (push: x, y, yaw), :mod:`~services.twin.fixtures`
  (push against a fixture), :mod:`~services.twin.rotate_sampler` (tipped about a support edge),
  :mod:`~services.twin.moveto_sampler` (on any resting face), dispatched by primitive in
  :mod:`~services.twin.generators`.
- :mod:`~services.twin.settle`: settle-and-filter in a pybullet world of the scene;
  :mod:`~services.twin.world_cache`: those worlds, cached per process.
- :mod:`~services.twin.reach` (IK reachability), :mod:`~services.twin.tools` (the tool's pose at a tool step),
  :mod:`~services.twin.ranking` (scores and order of the feasible candidates).
- :mod:`~services.twin.visual_prompts`: the top candidates drawn over a render of the scene.
- :mod:`~services.twin.pipeline`: one request end to end: chunks, runners, merging, ranking, rendering.

None of them imports FastAPI or Celery; :mod:`services.twin.app` (HTTP) and :mod:`services.twin.worker` (Celery
tasks over Redis) are thin adapters over :mod:`~services.twin.pipeline`.
"""
