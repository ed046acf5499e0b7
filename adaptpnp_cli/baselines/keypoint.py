"""The MOKA row of the paper's Table II, measured here: the planner's plan with 2D-keypoint sub-goals, no reflection.

As the paper's extended MOKA: the same planner backend chooses a plan of prehensile and non-prehensile primitives,
every sub-goal is a 2D keypoint plus depth with a fixed rotation, the twin samples nothing, renders no candidates
and nothing selects among them, and a failed plan is final. It reuses the no-pose ablation's pieces
(:mod:`services.gateway.jobs.keypoint`, task option ``subgoals="keypoint"``); what it adds is the other half of the
difference from AdaptPNP, made explicit here:

- **no reflection**: ``max_replans`` is 0, whatever ``--max-replans`` says (the no-pose ablation keeps 3 replans);
- **the rotation rule**: ``rotate`` tips the object a fixed 90 degrees toward the keypoint over the support edge
  facing it; ``push`` and ``moveto`` keep the current orientation (a 2D keypoint carries none)
  (:func:`services.gateway.jobs.keypoint.keypoint_subgoal`).
"""

from __future__ import annotations

from typing import Any

#: Task options of a keypoint-baseline trial (merged over the trial's own options).
KEYPOINT_OPTIONS: dict[str, Any] = {"subgoals": "keypoint", "max_replans": 0}


def keypoint_options(options: dict[str, Any]) -> dict[str, Any]:
    """A trial's task options turned into the keypoint baseline's: keypoint sub-goals, no replans."""
    return {**options, **KEYPOINT_OPTIONS}
