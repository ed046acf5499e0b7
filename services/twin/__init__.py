"""The digital twin service: sub-goal pose sampling, settling, feasibility, ranking and visual prompts.

Domain code (:mod:`services.twin.sampler`, :mod:`services.twin.ranking`, :mod:`services.twin.prompts`)
imports neither FastAPI nor Celery; :mod:`services.twin.app` (HTTP) and :mod:`services.twin.worker`
(Celery tasks over Redis) are thin adapters around it.
"""
