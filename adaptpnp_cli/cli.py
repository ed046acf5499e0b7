"""The ``adaptpnp`` command: demo (embedded), bench, up (distributed), serve, openapi, scene export.

Exit codes: 0 success, 1 the task failed, 2 an error (bad arguments, a service down, ...).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

SERVICES = ("gateway", "planner", "twin", "executor")


def _app_factory(service: str):
    """``create_app`` of a service, imported lazily (pybullet loads only for the services that need it)."""
    if service not in SERVICES:
        raise SystemExit(f"unknown service {service!r}; choose one of {', '.join(SERVICES)}")
    module = __import__(f"services.{service}.app", fromlist=["create_app"])
    return module.create_app


def openapi_documents() -> dict[str, str]:
    """The OpenAPI document of every service as YAML text, keyed by service name."""
    import yaml

    docs = {}
    for service in SERVICES:
        app = _app_factory(service)()
        docs[service] = yaml.safe_dump(app.openapi(), sort_keys=True, allow_unicode=True, width=120)
    return docs


def cmd_openapi(args: argparse.Namespace) -> int:
    out = Path(args.dir)
    docs = openapi_documents()
    if args.check:
        stale = []
        for service, text in docs.items():
            path = out / f"{service}.yaml"
            if not path.exists() or path.read_text() != text:
                stale.append(str(path))
        if stale:
            print(f"OpenAPI specs differ from the code: {', '.join(stale)}; run `adaptpnp openapi` and commit.")
            return 1
        print(f"OpenAPI specs in {out}/ match the code ({len(docs)} services).")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    for service, text in docs.items():
        (out / f"{service}.yaml").write_text(text)
        print(f"wrote {out / f'{service}.yaml'}")
    return 0


def cmd_scene_export(args: argparse.Namespace) -> int:
    from adaptpnp.benchmarks import get

    try:
        task = get(args.task)
    except KeyError as exc:
        print(exc.args[0], file=sys.stderr)
        return 2
    text = task.make_scene(args.seed).model_dump_json(indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
    else:
        print(text)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from adaptpnp_cli.embedded import run_demo

    return run_demo(
        task=args.task,
        seed=args.seed,
        out=Path(args.out),
        instruction=args.instruction,
        max_replans=args.max_replans,
        planner_backend=args.planner,
        quiet=args.quiet,
        spec_file=Path(args.spec) if args.spec else None,
        record=args.record,
    )


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    factory = _app_factory(args.service)
    settings_module = __import__(f"services.{args.service}.settings", fromlist=["x"])
    settings = getattr(settings_module, f"{args.service.capitalize()}Settings")()
    host = args.host or settings.host
    port = args.port or settings.port
    refusal = exposure_refusal(args.service, host, settings)
    if refusal is not None:
        print(refusal, file=sys.stderr)
        return 2
    os.environ[f"{args.service.upper()}_HOST"] = host  # the app's own start-up check sees the real bind address
    from services.common.logging import configure_logging

    configure_logging(args.service)  # JSON lines (text on a terminal); uvicorn's loggers propagate to it
    uvicorn.run(factory, factory=True, host=host, port=port, log_level=args.log_level, log_config=None)
    return 0


def exposure_refusal(service: str, host: str, settings: object) -> str | None:
    """Why ``service`` must not listen on ``host`` (beyond loopback without its credentials), or ``None``."""
    from services.common.auth import INTERNAL_TOKEN_ENV, ExposureError, check_exposure, internal_token

    try:
        if service == "gateway":
            from services.gateway.auth import KeyFileError, Keyring

            try:
                protected = Keyring.from_settings(settings).enabled  # type: ignore[arg-type]
            except KeyFileError as exc:
                return str(exc)
            check_exposure(service, host, protected=protected, variable="GATEWAY_API_KEYS or GATEWAY_API_KEYS_FILE")
        else:
            check_exposure(service, host, protected=internal_token() is not None, variable=INTERNAL_TOKEN_ENV)
    except ExposureError as exc:
        return str(exc)
    return None


def cmd_up(args: argparse.Namespace) -> int:
    from adaptpnp_cli.supervisor import Stack, StackConfig

    config = StackConfig(
        redis_url=args.redis_url,
        host=args.host,
        gateway_port=args.gateway_port,
        planner_port=args.planner_port,
        twin_port=args.twin_port,
        executor_port=args.executor_port,
        twin_workers=args.twin_workers,
        gateway_workers=args.gateway_workers,
        log_dir=Path(args.log_dir) if args.log_dir else None,
        flower_port=args.flower_port if args.flower else None,
    )
    return Stack(config).run_forever()


def build_parser() -> argparse.ArgumentParser:
    from adaptpnp_cli.supervisor import StackConfig

    defaults = StackConfig.from_env()
    parser = argparse.ArgumentParser(prog="adaptpnp", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="run one benchmark task end to end in this process (no Redis, no servers)")
    demo.add_argument("--task", default="box", help="benchmark task name (see `adaptpnp benchmarks`)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the task's reset")
    demo.add_argument("--out", required=True, help="directory for report.json and the images")
    demo.add_argument("--instruction", default=None, help="instruction (default: the task's own)")
    demo.add_argument("--max-replans", type=int, default=3, help="replans allowed after the first plan")
    demo.add_argument("--planner", default="offline", choices=["offline", "openai", "oracle"], help="planner backend")
    demo.add_argument("--quiet", action="store_true", help="print only the final line")
    demo.add_argument(
        "--record",
        action="store_true",
        help="also write recording.rrd (a Rerun recording: open it with `rerun recording.rrd`; needs the rerun extra)",
    )
    demo.add_argument(
        "--spec",
        default=None,
        help="run this scene spec file (JSON: a scene spec or a POST /v1/tasks body) instead of --task; "
        "--seed is then the request's options.seed",
    )
    demo.set_defaults(func=cmd_demo)

    up = sub.add_parser("up", help="start the four services and the Celery workers on this machine")
    up.add_argument(
        "--redis-url", default=defaults.redis_url, help="Redis for records, broker and results (env REDIS_URL)"
    )
    up.add_argument("--host", default=defaults.host, help="interface the HTTP services bind to")
    up.add_argument("--gateway-port", type=int, default=defaults.gateway_port, help="(env GATEWAY_PORT)")
    up.add_argument("--planner-port", type=int, default=defaults.planner_port, help="(env PLANNER_PORT)")
    up.add_argument("--twin-port", type=int, default=defaults.twin_port, help="(env TWIN_PORT)")
    up.add_argument("--executor-port", type=int, default=defaults.executor_port, help="(env EXECUTOR_PORT)")
    up.add_argument("--twin-workers", type=int, default=defaults.twin_workers, help="twin worker processes")
    up.add_argument("--gateway-workers", type=int, default=defaults.gateway_workers, help="episode worker processes")
    up.add_argument(
        "--log-dir", default=None, help="write each process's log to this directory instead of the terminal"
    )
    up.add_argument("--flower", action="store_true", help="also start Flower, Celery's monitor (the flower extra)")
    up.add_argument("--flower-port", type=int, default=defaults.flower_port or 5555, help="Flower's port")
    up.set_defaults(func=cmd_up)

    serve = sub.add_parser("serve", help="run one HTTP service (settings from its environment variables)")
    serve.add_argument("service", choices=SERVICES)
    serve.add_argument("--host", default=None)
    serve.add_argument("--port", type=int, default=None)
    serve.add_argument("--log-level", default="info")
    serve.set_defaults(func=cmd_serve)

    oa = sub.add_parser("openapi", help="write openapi/<service>.yaml from the apps (--check: exit 1 on drift)")
    oa.add_argument("--dir", default="openapi")
    oa.add_argument("--check", action="store_true")
    oa.set_defaults(func=cmd_openapi)

    scene = sub.add_parser("scene", help="scene utilities")
    scene_sub = scene.add_subparsers(dest="scene_command", required=True)
    export = scene_sub.add_parser("export", help="print a benchmark task's scene spec as JSON")
    export.add_argument("task")
    export.add_argument("--seed", type=int, default=0)
    export.add_argument("--out", default=None, help="write to this file instead of stdout")
    export.set_defaults(func=cmd_scene_export)

    settings = sub.add_parser("settings", help="print every environment setting as markdown tables")
    settings.set_defaults(func=cmd_settings)

    api_key = sub.add_parser(
        "api-key", help="print a new random API key and its GATEWAY_API_KEYS_FILE line (sha256:<hex>)"
    )
    api_key.set_defaults(func=cmd_api_key)

    bench = sub.add_parser("benchmarks", help="list the benchmark tasks")
    bench.set_defaults(func=cmd_benchmarks)

    from adaptpnp_cli.bench import add_arguments as add_bench_arguments

    run_bench = sub.add_parser("bench", help="run benchmark trials in parallel and compare with the paper's table")
    add_bench_arguments(run_bench)
    run_bench.set_defaults(func=cmd_bench)

    from adaptpnp_cli.bench_twin import add_arguments as add_bench_twin_arguments

    bench_twin = sub.add_parser(
        "bench-twin",
        help="measure the twin's throughput through Celery workers (candidates/s per worker, 2-worker speedup, "
        "one job with renders)",
    )
    add_bench_twin_arguments(bench_twin)
    bench_twin.set_defaults(func=cmd_bench_twin)
    return parser


def cmd_bench(args: argparse.Namespace) -> int:
    from adaptpnp_cli.bench import run_command

    return run_command(args)


def cmd_bench_twin(args: argparse.Namespace) -> int:
    from adaptpnp_cli.bench_twin import run_command

    return run_command(args)


def cmd_settings(_: argparse.Namespace) -> int:
    from adaptpnp_cli.settings_doc import settings_markdown

    print(settings_markdown())
    return 0


def cmd_api_key(_: argparse.Namespace) -> int:
    from services.gateway.auth import new_api_key

    key, line = new_api_key()
    print(f"key (give it to the client; it is not stored): {key}")
    print(f"line for GATEWAY_API_KEYS_FILE: {line}")
    return 0


def cmd_benchmarks(_: argparse.Namespace) -> int:
    from adaptpnp.benchmarks import REGISTRY

    for task in REGISTRY.values():
        print(f"{task.name:12s} {task.kind:20s} {task.description}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
