"""The episode loop as a chain of queued jobs (domain code: no FastAPI, no Celery).

One attempt ``a`` of a task runs these jobs, each created and enqueued by the one before::

    plan(a) -> [sample(a, i) -> select(a, i)] -> execute(a, i) -> ... -> (task succeeded)
                                  any failure -> reflect(a) -> plan(a + 1)  (while replans are left)

Modules, bottom to top: :mod:`.chain` (job ids, successor records, seeds), :mod:`.context` (what a job
handler runs with: records, clients, artefacts, the planning budget, the ``JobOutcome`` it returns),
:mod:`.evaluation` (the final pose against the target), :mod:`.grounding` (a place word to a world
anchor); one module per job kind (:mod:`.plan`, :mod:`.sample`, :mod:`.keypoint`, :mod:`.select`,
:mod:`.execute`, :mod:`.reflect`); :mod:`.runner` on top (dispatch, failure handling, commit). See
``docs/gateway.md``.
"""
