"""``python -m dem FILE --out DIR``: run a ``kind: dem`` scenario (see dem.output)."""

import argparse
import sys

from dem.errors import BlowUpError, InputError
from dem.output import run_dem_scenario
from dem.schema import apply_override, load_yaml_file


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, run, print a one-line summary; errors as one message, exit 2/3."""
    parser = argparse.ArgumentParser(prog="python -m dem", description=__doc__)
    parser.add_argument("file", help="scenario YAML with kind: dem")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="dotted override, e.g. dem.dt_s=2e-7")
    args = parser.parse_args(argv)
    try:
        raw = load_yaml_file(args.file)
        for assignment in args.set:
            apply_override(raw, assignment)
        if raw.get("kind") != "dem":
            raise InputError("kind", f"{raw.get('kind')!r}; python -m dem runs kind: dem only")
        results = run_dem_scenario(raw, args.out, seed=args.seed)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except BlowUpError as error:
        print(f"error: {error}", file=sys.stderr)
        return 3
    print(f"{results['n_particles']} particles, {results['steps']} steps of {results['dt_s']:.4g} s "
          f"({results['dt_note']}); status {results['status_counts']}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
