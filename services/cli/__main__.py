"""`nocode` (or python -m services.cli): the keyboard intent source.

  nocode say "take point"     send one command, print the FSM's answer (exit 1 if it was refused)
  nocode prompt               type commands at a prompt
  nocode state                print the current state
"""

from __future__ import annotations

import argparse
import sys

from services.cli.client import IntentClient, NoAnswer
from services.cli.config import CliSettings
from services.cli.render import result_lines, state_line
from shared.bus import BusError
from shared.config import ConfigError, load_settings
from shared.messages import Outcome
from shared.vocabulary import ParseError


def _say(client: IntentClient, text: str) -> int:
    try:
        result = client.say(text)
    except ParseError as exc:
        print(f"✗ {exc}")
        return 1
    print("\n".join(result_lines(result)))
    return 1 if result.outcome is Outcome.rejected else 0


def _prompt(client: IntentClient) -> int:
    print(state_line(client.wait_state()))
    print("type a command ('help' lists them, Ctrl-D quits)")
    for line in sys.stdin:
        if line.strip():
            _say(client, line.strip())
            print(state_line(client.wait_state()))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="nocode", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="action", required=True)
    sub.add_parser("say").add_argument("text", nargs="+")
    sub.add_parser("prompt")
    sub.add_parser("state")
    args = parser.parse_args(argv)
    try:
        settings = load_settings(CliSettings)
        with IntentClient(settings.bus, settings.cell, settings.reply_timeout_s) as client:
            if args.action == "say":
                return _say(client, " ".join(args.text))
            if args.action == "prompt":
                return _prompt(client)
            print(state_line(client.wait_state()))
            return 0
    except (ConfigError, BusError, NoAnswer) as exc:
        print(f"nocode: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
