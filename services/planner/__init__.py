"""The planner service: task planner, reflector and sub-goal selector behind one HTTP API.

Backends: ``offline`` (deterministic rules over the scene description and the attempt history,
no network) and ``openai`` (any OpenAI-compatible multimodal chat-completions endpoint).
"""
