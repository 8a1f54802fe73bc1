#!/usr/bin/env python3
"""Write what is generated from the parameter schemas (config/<node>.parameters.yaml):
docs/parameters.md, the README's node tables (between its node-parameters markers) and the
defaults files config/<node>.yaml.

    python tools/parameter_docs.py          # write them
    python tools/parameter_docs.py --check  # exit 1 naming each file that differs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # the checkout's package, also without an install

from lwa4_posture_control.parameters.docs import generated_files  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a generated file is out of date")
    args = parser.parse_args(argv)
    try:
        files = generated_files(ROOT)
    except (OSError, ValueError) as exc:
        print(f"parameter_docs: error: {exc}", file=sys.stderr)
        return 2
    stale = [path for path, text in files.items()
             if not path.is_file() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"parameter_docs: {path.relative_to(ROOT)} is out of date: run "
                  "python tools/parameter_docs.py", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(files[path])
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
