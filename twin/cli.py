"""The ``twin`` command: validate, list, run, mistral, sweep and bench scenarios.

Every user error ends the command with one line on stderr and exit status 2 (a simulation that
blew up: 3; a sweep with failed points: 1; a run stopped with Ctrl-C after writing its
checkpoint: 130). No tracebacks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import typing
from pathlib import Path

from dem.errors import BlowUpError, InputError
from twin import scenario as scenarios
from twin.checkpoint import Interrupted
from twin.gap.command import add_gap_parser, run_gap
from twin.regress import add_regress_parser, run_regress
from twin.rundir import RunDir
from twin.sweep import SweepIncomplete

EXIT_USER_ERROR = 2
EXIT_BLOW_UP = 3
EXIT_SWEEP_INCOMPLETE = 1
EXIT_INTERRUPTED = 130


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="twin",
        description="Digital twin of the Enceladus sample chain (MuJoCo + numba DEM).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("validate", help="check a scenario file without running it")
    p.add_argument("file", help="scenario YAML file or library name")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a field by its dotted path (repeatable)")

    sub.add_parser("list", help="list the scenario library (name, kind, reference)")

    p = sub.add_parser("schema", help="document every key of a scenario kind (type, unit, meaning)")
    p.add_argument("kind", choices=scenarios.KINDS)

    p = sub.add_parser("run", help="run a scenario into its own run directory")
    p.add_argument("file", nargs="?", help="scenario YAML file or library name")
    p.add_argument("--out", type=Path, help="run directory (default runs/<name>-<UTC time>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a field by its dotted path, e.g. dem.dt_s=2e-6 (repeatable)")
    p.add_argument("--scale", type=float, metavar="F",
                   help="shrink particle counts by F in (0, 1]: bed footprint x sqrt(F)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--checkpoint-every", type=float, metavar="SECONDS", dest="checkpoint_s",
                   help="write a checkpoint every SECONDS of simulated time")
    p.add_argument("--resume", type=Path, metavar="DIR",
                   help="continue the interrupted run in DIR (same scenario, seed, overrides)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("mistral", help="MISTRAL lander stability: F_s,max or a design envelope")
    p.add_argument("file", help="MISTRAL scenario YAML file or library name")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")
    p.add_argument("--out", type=Path, help="directory for envelope data and plots")

    p = sub.add_parser("sweep", help="run a sensitivity sweep on Dask (kind: sweep)")
    p.add_argument("file", help="sweep scenario YAML file or library name")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of an existing Dask scheduler (default: an embedded cluster)")
    p.add_argument("--out", type=Path,
                   help="sweep directory (default runs/<name>; an existing one is resumed)")
    p.add_argument("--scale", type=float, metavar="F", help="--scale passed to every point")

    p = sub.add_parser("bench", help="benchmarks (particle-steps per second)")
    bench = p.add_subparsers(dest="target", required=True, metavar="TARGET")
    b = bench.add_parser("dem", help="DEM solver throughput on a settled bed")
    b.add_argument("--particles", type=int, default=20000, help="lattice bed size")
    b.add_argument("--threads", type=int, default=1, help="numba threads")
    b.add_argument("--steps", type=int, default=200, help="steps timed after the warm-up")
    b.add_argument("--bed", type=Path, help="start from this configuration (.npz)")
    b.add_argument("--mode", choices=("exact", "tsuji"), default="exact",
                   help="restitution mode: exact (the default) or tsuji, as LIGGGHTS's hertz model")
    b.add_argument("--json", action="store_true", help="print a JSON object")

    add_regress_parser(sub)
    add_gap_parser(sub)
    return parser


def cmd_validate(args) -> int:
    raw = scenarios.load_raw(args.file, args.overrides)
    scenario = scenarios.validate(raw, deep=True)
    if scenario.kind == "sweep":
        from twin.sweep import plan

        print(f"{args.file}: {len(plan(scenario.blocks['sweep'], check=False))} unique points")
    print(f"{args.file}: ok ({scenario.kind} scenario '{scenario.name}')")
    return 0


def cmd_list(args) -> int:
    for path in scenarios.library():
        try:
            raw = scenarios.load_raw(path)
            header = scenarios.load(scenarios.Header, {
                k: raw.get(k) for k in ("kind", "name", "description", "reference") if k in raw
            })
            print(f"{header.name:32s} {header.kind:8s} {header.reference}")
        except InputError as exc:
            print(f"{path.stem:32s} {'invalid':8s} {exc}")
    return 0


def cmd_schema(args) -> int:
    from dem.schema import describe

    if args.kind in scenarios.KIND_LOADERS:
        config_class = typing.get_type_hints(scenarios.KIND_LOADERS[args.kind]).get("return")
        tables = {"": (config_class, True)}
    else:
        tables = {"": (scenarios.Header, True), **scenarios.KIND_BLOCKS[args.kind]}
    for key, (cls, _) in tables.items():
        for member in typing.get_args(cls) or (cls,):
            for path, type_name, unit, doc in describe(member, f"{key}." if key else ""):
                print(f"{path:48s} {type_name:28s} {unit:8s} {doc}")
    return 0


def cmd_run(args) -> int:
    from twin.runners import resumable, run_scenario

    if args.resume is not None:
        if args.file or args.overrides or args.scale is not None or args.out is not None:
            raise InputError("--resume", "give only --resume DIR: the scenario, overrides, "
                             "scale and seed are read from the run directory")
        run_dir = RunDir(args.resume)
        raw, info = run_dir.read_setup()
        if run_dir.file("results.json").is_file():
            raise InputError("--resume", f"{args.resume} already finished (results.json exists)")
        seed, overrides = info["seed"], tuple(info["overrides"])
        checkpoint_s = info.get("checkpoint_interval_s")
    else:
        if not args.file:
            raise InputError("run", "give a scenario FILE (or --resume DIR)")
        raw = scenarios.load_raw(args.file, args.overrides, args.scale)
        seed, overrides, checkpoint_s = args.seed, tuple(args.overrides), args.checkpoint_s
    scenario = scenarios.validate(raw)
    if args.resume is not None and not resumable(scenario.kind):
        raise InputError("--resume", f"{scenario.kind} runs write no checkpoints; run it again")
    if args.resume is None:
        run_dir = RunDir.create(scenario.name, args.out)
        run_dir.write_setup(raw, {
            "argv": sys.argv, "scenario_file": str(args.file), "kind": scenario.kind,
            "seed": seed, "scale": args.scale, "overrides": list(overrides),
            "checkpoint_interval_s": checkpoint_s,
        })
        run_dir.write_json("resolved.json", scenario.resolved())
    run_dir.start_log()
    try:
        results = run_scenario(scenario, run_dir, seed, overrides,
                               show_progress=not args.no_progress,
                               checkpoint_interval_s=checkpoint_s)
    except Interrupted as exc:
        print(f"twin: {exc}; resume with: twin run --resume {run_dir.path}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        run_dir.stop_log()
    print(f"{scenario.name}: finished in {results['wall_time_s']:.3g} s; results in {run_dir.path}")
    return 0


def cmd_mistral(args) -> int:
    from twin.mistral_run import run_mistral

    raw = scenarios.load_raw(args.file, args.overrides)
    scenario = scenarios.validate(raw)
    if scenario.kind != "mistral":
        raise InputError("kind", f"'{scenario.kind}': twin mistral needs a kind: mistral scenario")
    out = args.out
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    run_mistral(raw, list(args.overrides), out, args.json)
    return 0


def cmd_sweep(args) -> int:
    from twin.sweep import run_sweep

    raw = scenarios.load_raw(args.file, args.overrides)
    scenario = scenarios.validate(raw)
    if scenario.kind != "sweep":
        raise InputError("kind", f"'{scenario.kind}': twin sweep needs a kind: sweep scenario")
    out = args.out if args.out is not None else Path("runs") / scenario.name
    summary = run_sweep(scenario, out, scheduler=args.scheduler, scale=args.scale)
    print(f"{scenario.name}: {summary['finished']} of {summary['points']} points finished, "
          f"{summary['failed']} failed; tables in {out}")
    return 0 if summary["failed"] == 0 else 1


def cmd_bench(args) -> int:
    from dem.bench import run_bench

    if args.bed is not None and not args.bed.is_file():
        raise InputError("--bed", f"{args.bed}: no such file")
    result = run_bench(particles=args.particles, threads=args.threads, steps=args.steps,
                       bed_file=None if args.bed is None else str(args.bed),
                       restitution_mode=args.mode)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for key, value in result.items():
            print(f"{key:24s} {value}")
    return 0


COMMANDS = {"validate": cmd_validate, "list": cmd_list, "schema": cmd_schema, "run": cmd_run,
            "mistral": cmd_mistral, "sweep": cmd_sweep, "bench": cmd_bench,
            "regress": run_regress, "gap": run_gap}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``twin`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except InputError as exc:
        return _fail(str(exc), EXIT_USER_ERROR)
    except (FileNotFoundError, FileExistsError, IsADirectoryError, PermissionError) as exc:
        return _fail(str(exc), EXIT_USER_ERROR)
    except BlowUpError as exc:
        return _fail(str(exc), EXIT_BLOW_UP)
    except SweepIncomplete as exc:
        return _fail(str(exc), EXIT_SWEEP_INCOMPLETE)
    except KeyboardInterrupt:
        return _fail("interrupted", EXIT_INTERRUPTED)
    except BrokenPipeError:  # output piped into `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _fail(message: str, status: int) -> int:
    print(f"twin: error: {message}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
