"""python -m services.vision.record: make recordings for CI or later playback.

  python -m services.vision.record live --serial 123456789012 --seconds 20 --out my_session.db3
  python -m services.vision.record copy --src session.bag --out clip.db3 [--first N] [--last M]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from services.vision.recording import copy_recording, record_live


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.vision.record", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="action", required=True)
    live = sub.add_parser("live", help="record a connected RealSense")
    live.add_argument("--serial", default="")
    live.add_argument("--seconds", type=float, default=10.0)
    live.add_argument("--out", type=Path, required=True)
    copy = sub.add_parser("copy", help="re-record (part of) a .db3/.bag recording")
    copy.add_argument("--src", type=Path, required=True)
    copy.add_argument("--out", type=Path, required=True)
    copy.add_argument("--first", type=int, default=0)
    copy.add_argument("--last", type=int, default=None)
    args = parser.parse_args(argv)
    if args.out.suffix != ".db3":
        print("record: --out must end in .db3", file=sys.stderr)
        return 2
    try:
        if args.action == "live":
            record_live(args.out, args.serial, args.seconds)
            print(f"record: {args.out}")
        else:
            if not args.src.is_file():
                print(f"record: {args.src} does not exist", file=sys.stderr)
                return 2
            print(f"record: {copy_recording(args.src, args.out, args.first, args.last)} framesets → {args.out}")
    except RuntimeError as exc:
        print(f"record: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
