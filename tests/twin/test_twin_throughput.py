"""Throughput figure of the twin (printed, not asserted against a time: it depends on the machine)."""

from __future__ import annotations

from adaptpnp_cli import bench_twin as bench


def test_throughput_figures_are_measured(capsys) -> None:
    figures = bench.run(n=1024)
    with capsys.disabled():
        print(
            f"\ntwin throughput (one process): box {figures['single_object_per_s']:.0f} candidates/s, "
            f"six-object clutter {figures['clutter_per_s']:.0f} candidates/s, "
            f"one 64-candidate job with 4 renders {figures['job_with_renders_s']:.3f} s"
        )
    assert figures["single_object_per_s"] > 0 and figures["clutter_per_s"] > 0
    assert figures["job_with_renders_s"] > 0
