"""The part of URScript the simulator executes: a program `def name(): ... end` made of motion and I/O
statements with literal arguments (what ur_rtde injects and what our code generators write).

A program that uses anything else is refused with the line, as a controller refuses a script that does
not compile, rather than run half of it."""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field

RTDE_CONTROL_MARKER = "def rtde_control():"
_DEF = re.compile(r"^def\s+([A-Za-z_]\w*)\s*\(\s*\)\s*:\s*$")
_CALL = re.compile(r"^([A-Za-z_]\w*)\s*\((.*)\)\s*$")
_OFFSET = re.compile(r"reg_offset_int\s*=\s*(\d+)")
MOTIONS = ("movel", "movej", "movep")
POSITIONAL = {"movel": ("a", "v", "t", "r"), "movej": ("a", "v", "t", "r"), "movep": ("a", "v", "r")}
DEFAULTS = {"movel": {"a": 1.2, "v": 0.25, "r": 0.0}, "movej": {"a": 1.4, "v": 1.05, "r": 0.0},
            "movep": {"a": 1.2, "v": 0.25, "r": 0.0}}


class ScriptError(ValueError):
    pass


@dataclass(frozen=True)
class Statement:
    op: str
    line: int
    target: tuple[float, ...] = ()
    is_pose: bool = False
    params: dict = field(default_factory=dict)


@dataclass
class Program:
    name: str
    statements: list[Statement]
    is_rtde_control: bool = False
    register_offset: int = 0


def _literal(text: str, line: int):
    text = text.strip()
    is_pose = text.startswith("p[")
    try:
        value = ast.literal_eval(text[1:] if is_pose else text)
    except (ValueError, SyntaxError):
        raise ScriptError(f"line {line}: {text!r} is not a literal the simulator can evaluate") from None
    return value, is_pose


def _integer(text: str, line: int) -> int:
    """An integer or a sum of integers (ur_rtde writes `0 +24` for a register offset)."""
    try:
        return sum(int(t) for t in text.split("+"))
    except ValueError:
        raise ScriptError(f"line {line}: {text.strip()!r} is not an integer") from None


def _split_args(text: str) -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur)
    return parts


def _statement(op: str, args: str, line: int) -> Statement:
    parts = _split_args(args)
    if op in MOTIONS:
        if not parts:
            raise ScriptError(f"line {line}: {op} needs a target")
        target, is_pose = _literal(parts[0], line)
        if len(target) != 6:
            raise ScriptError(f"line {line}: {op} target needs 6 values")
        params = dict(DEFAULTS[op])
        for i, part in enumerate(parts[1:]):
            if "=" in part:
                key, value = (s.strip() for s in part.split("=", 1))
            else:
                key, value = POSITIONAL[op][i], part
            if key not in POSITIONAL[op]:
                raise ScriptError(f"line {line}: {op} has no parameter {key!r}")
            params[key] = float(_literal(value, line)[0])
        if op == "movep" and not is_pose:
            raise ScriptError(f"line {line}: movep needs a pose p[...]")
        return Statement(op, line, tuple(float(v) for v in target), is_pose, params)
    if op == "set_tcp":
        pose, is_pose = _literal(parts[0], line) if parts else ((), False)
        if not is_pose or len(pose) != 6:
            raise ScriptError(f"line {line}: set_tcp needs a pose p[...]")
        return Statement(op, line, tuple(float(v) for v in pose), True)
    if op == "set_standard_digital_out":
        if len(parts) != 2:
            raise ScriptError(f"line {line}: set_standard_digital_out(n, value)")
        return Statement(op, line, params={"n": int(_literal(parts[0], line)[0]),
                                           "value": bool(_literal(parts[1], line)[0])})
    if op == "write_output_integer_register":
        register, value = (_integer(p, line) for p in parts)
        return Statement(op, line, params={"n": register, "value": value})
    if op in ("sleep", "signal_async_progress"):
        return Statement(op, line, params={"value": float(_literal(parts[0], line)[0])})
    if op == "textmsg":
        return Statement(op, line, params={"text": args.strip()})
    raise ScriptError(f"line {line}: {op}() is not supported by the simulator")


def parse(text: str) -> Program:
    """A whole program as sent to the script port."""
    if RTDE_CONTROL_MARKER in text:
        return _parse_rtde_control(text)
    lines = text.splitlines()
    name, body = None, []
    for number, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if name is None:
            m = _DEF.match(line)
            if not m:
                raise ScriptError(f"line {number}: a program starts with 'def name():', not {line!r}")
            name = m.group(1)
            continue
        if line == "end":
            break
        m = _CALL.match(line)
        if not m:
            raise ScriptError(f"line {number}: {line!r} is not supported by the simulator")
        body.append((m.group(1), m.group(2), number))
    else:
        raise ScriptError("the program has no 'end'")
    statements = [_statement(op, args, n) for op, args, n in body]
    return Program(name, statements)


def _parse_rtde_control(text: str) -> Program:
    """ur_rtde's control script: only its injected path (movel/movej/movep lines) and register offset matter;
    the rest is the command loop the controller emulates."""
    statements = []
    start = text.find("def exec_move_path():")
    if start >= 0:
        for number, raw in enumerate(text[start:].splitlines()[1:], 1):
            line = raw.split("#", 1)[0].strip()
            if line == "end" or line.startswith(("def ", "thread ")):
                break  # the end of exec_move_path
            m = _CALL.match(line)
            if m and m.group(1) in MOTIONS + ("signal_async_progress",):
                statements.append(_statement(m.group(1), m.group(2), number))
    offset = _OFFSET.search(text)
    return Program("rtde_control", statements, True, int(offset.group(1)) if offset else 0)
