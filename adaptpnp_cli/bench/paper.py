"""The paper's tables as data: Table II (methods x tasks) and Table IV (ablations), in the paper's column order.

Other rows (baselines, ablations) are printed beside ours from here; nothing in this module runs anything.
"""

from __future__ import annotations

#: Task names in the paper's column order.
TASK_ORDER: tuple[str, ...] = ("box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher")

#: Column headings as the paper writes them.
TASK_LABELS: dict[str, str] = {
    "box": "Box",
    "book": "Book",
    "edge": "Edge",
    "wall": "Wall",
    "slope": "Slope",
    "slot": "Slot",
    "tool_hook": "Tool Hook",
    "tool_pusher": "Tool Pusher",
}

#: The paper's Table II (simulation, successes out of 10 trials per task), row name -> task -> successes.
PAPER_TABLE_II: dict[str, dict[str, int]] = {
    "MPC": dict(zip(TASK_ORDER, (8, 1, 0, 0, 0, 0, 0, 0), strict=True)),
    "RL": dict(zip(TASK_ORDER, (9, 3, 0, 0, 0, 0, 0, 0), strict=True)),
    "MOKA": dict(zip(TASK_ORDER, (2, 0, 1, 3, 2, 1, 1, 0), strict=True)),
    "MolmoAct": dict(zip(TASK_ORDER, (3, 0, 0, 0, 1, 0, 0, 0), strict=True)),
    "OpenVLA": dict(zip(TASK_ORDER, (1, 0, 0, 0, 0, 0, 0, 0), strict=True)),
    "AdaptPNP": dict(zip(TASK_ORDER, (9, 7, 6, 8, 5, 9, 6, 3), strict=True)),
}

#: The paper's Table IV (ablations, out of 10; only these four tasks were run).
PAPER_TABLE_IV: dict[str, dict[str, int]] = {
    "AdaptPNP w/o pose": {"book": 3, "wall": 2, "slot": 4, "tool_hook": 1},
    "AdaptPNP w/o reflection": {"book": 0, "wall": 1, "slot": 0, "tool_hook": 0},
    "AdaptPNP": {"book": 7, "wall": 8, "slot": 9, "tool_hook": 6},
}

#: Trials per task in the paper.
PAPER_TRIALS = 10

#: Ablations this version can run, name -> what it changes.
ABLATIONS: dict[str, str] = {
    "no-reflection": "plan once, never replan (max replans 0): the first plan's outcome is final",
    "no-pose": "2D keypoint plus depth sub-goals with a fixed orientation (the current one; a 90-degree tip toward "
    "the keypoint for rotate), no sampling in the twin and no selection (task option subgoals='keypoint')",
}

#: The paper's Table IV row each ablation corresponds to.
ABLATION_PAPER_ROWS: dict[str, str] = {
    "no-reflection": "AdaptPNP w/o reflection",
    "no-pose": "AdaptPNP w/o pose",
}

#: The paper's Table II row each ``--method`` corresponds to (ours measured, theirs quoted).
METHOD_PAPER_ROWS: dict[str, str] = {"adaptpnp": "AdaptPNP", "mppi": "MPC", "keypoint": "MOKA"}

#: How the results tables name each method's measured row.
METHOD_LABELS: dict[str, str] = {"adaptpnp": "AdaptPNP", "mppi": "MPPI", "keypoint": "keypoint VLM (MOKA-style)"}

#: Paper rows every results table shows: Table II, then Table IV's ablation rows.
PAPER_ROWS: tuple[str, ...] = (*PAPER_TABLE_II, "AdaptPNP w/o pose", "AdaptPNP w/o reflection")
