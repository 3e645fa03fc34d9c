"""python -m testbed.vision.make_recording: write a synthetic .db3 recording (and its ground truth).

  python -m testbed.vision.make_recording --out build/recordings/demo.db3 [--scenario demo] [--seed 7]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from testbed.vision.recordings import is_current, write_synthetic
from testbed.vision.scenarios import SCENARIOS
from testbed.vision.synthetic import CameraModel, FixturesMissing, HandCrop, MarkerSpec, Scene, overhead_camera

DEFAULT_HAND = "none_00b85ea4"


def scene(hand: str = DEFAULT_HAND, seed: int = 7) -> Scene:
    crops = {c.name: c for c in HandCrop.load_all()}
    if hand not in crops:
        raise FixturesMissing(f"no hand crop {hand!r} (have: {', '.join(crops)})")
    return Scene(CameraModel(), overhead_camera(), MarkerSpec(), crops[hand], seed=seed)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m testbed.vision.make_recording", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--scenario", choices=sorted(SCENARIOS), default="demo")
    parser.add_argument("--hand", default=DEFAULT_HAND)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--if-missing", action="store_true", help="do nothing if the recording exists")
    args = parser.parse_args(argv)
    if args.if_missing and is_current(args.out):
        return 0
    try:
        truth = write_synthetic(args.out, scene(args.hand, args.seed), SCENARIOS[args.scenario]())
    except FixturesMissing as exc:
        print(f"make_recording: {exc}", file=sys.stderr)
        return 2
    print(f"make_recording: {args.out} ({truth.name} beside it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
