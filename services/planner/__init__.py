"""The planner service: task planner, reflector, sub-goal selector and 2D grounding behind one HTTP API.

Backends (``services.planner.backends``): ``offline`` (deterministic rules over the scene description and
the attempt history, no network: ``services.planner.offline``), ``openai`` (any OpenAI-compatible
multimodal chat-completions endpoint) and ``oracle`` (each benchmark task's scripted plan). See
``docs/planner.md``.
"""
