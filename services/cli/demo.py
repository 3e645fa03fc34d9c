"""The scripted demo session (make demo): drives the FSM through its modes as a user would.

python -m services.cli.demo [--pace SECONDS]
"""

from __future__ import annotations

import argparse
import sys
import time

from services.cli.client import IntentClient, NoAnswer
from services.cli.config import CliSettings
from services.cli.render import result_lines, state_line
from shared.bus import BusError
from shared.config import ConfigError, load_settings

SESSION = [
    ("Enter teaching and point at things", ["teaching mode", "take point", "take point", "begin"]),
    ("A mode change mid-recording is refused, with the way out", ["playback mode"]),
    ("Finish the path, undo, ask for help, go home", ["end", "delete", "help", "home"]),
    ("Teleoperation: lock the hand, switch to rotation, release", ["teleoperation mode", "lock", "switch",
                                                                   "unlock", "home"]),
    ("Playback: set parameters by voice, an out-of-range one is refused",
     ["playback mode", "set speed 50", "set blend 5", "set speed 200", "play", "stop", "home"]),
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.cli.demo")
    parser.add_argument("--pace", type=float, default=0.8, help="seconds between commands")
    args = parser.parse_args(argv)
    try:
        settings = load_settings(CliSettings)
        with IntentClient(settings.bus, settings.cell, timeout_s=15.0) as client:
            print("demo: FSM is", state_line(client.wait_state()), flush=True)
            for title, phrases in SESSION:
                print(f"\n== {title}", flush=True)
                for phrase in phrases:
                    time.sleep(args.pace)
                    print(f"> {phrase}")
                    # the vocabulary refuses "set speed 200" before it is sent, as the voice NLU will
                    try:
                        print("\n".join(result_lines(client.say(phrase))))
                    except ValueError as exc:
                        print(f"✗ {exc}")
                    print("  ", state_line(client.wait_state()), flush=True)
            print("\ndemo: done", flush=True)
            return 0
    except (ConfigError, BusError, NoAnswer) as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
