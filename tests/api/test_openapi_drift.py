"""The committed openapi/*.yaml files are what the code serves."""

from __future__ import annotations

from pathlib import Path

import yaml

from adaptpnp_cli.cli import SERVICES, main, openapi_documents

ROOT = Path(__file__).resolve().parents[2]


def test_committed_specs_match_the_apps() -> None:
    docs = openapi_documents()
    assert set(docs) == set(SERVICES)
    for service, text in docs.items():
        committed = (ROOT / "openapi" / f"{service}.yaml").read_text()
        assert committed == text, f"openapi/{service}.yaml is stale: run `adaptpnp openapi` and commit"


def test_check_flag_fails_on_drift(tmp_path: Path, capsys) -> None:
    assert main(["openapi", "--dir", str(tmp_path)]) == 0
    assert main(["openapi", "--check", "--dir", str(tmp_path)]) == 0
    (tmp_path / "twin.yaml").write_text("openapi: 3.1.0\n")
    assert main(["openapi", "--check", "--dir", str(tmp_path)]) == 1
    assert "twin.yaml" in capsys.readouterr().out


def test_gateway_spec_carries_the_scene_schema() -> None:
    spec = yaml.safe_load((ROOT / "openapi" / "gateway.yaml").read_text())
    schemas = spec["components"]["schemas"]
    assert {"SceneSpec", "ObjectSpec", "Pose", "TargetSpec", "CameraSpec"} <= set(schemas)
    assert "unit quaternion" in schemas["Pose"]["properties"]["orientation"]["description"]
    ops = {op["operationId"] for path in spec["paths"].values() for op in path.values()}
    assert {"create_task", "get_task", "list_jobs", "task_events", "list_benchmarks"} <= ops
