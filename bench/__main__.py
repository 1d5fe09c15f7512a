"""``python -m bench [--quick] [--markdown FILE] [--profile]``: run and print the table."""

from __future__ import annotations

import argparse
from pathlib import Path

from .run import run
from .sizes import FULL, QUICK


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="small sizes: a smoke run under a minute")
    parser.add_argument("--markdown", type=Path, metavar="FILE", help="also write the report to FILE")
    parser.add_argument("--profile", action="store_true",
                        help="cProfile the frametree side of every row that misses its goal")
    parser.add_argument("--strict", action="store_true", help="stop at the first section that fails")
    args = parser.parse_args(argv)
    results = run(QUICK if args.quick else FULL, strict=args.strict, profile=args.profile, progress=True)
    text = results.markdown()
    print(text, end="")
    if args.markdown:
        args.markdown.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
