"""How the keyboard tools print the FSM's answers."""

from shared.messages import FsmState, IntentResult, Outcome


def state_line(state: FsmState) -> str:
    where = state.mode.value if state.sub_state == state.mode.value else f"{state.mode.value} / {state.sub_state}"
    return f"[{where}] allowed: {', '.join(c.value for c in state.allowed_commands)}"


def result_lines(result: IntentResult) -> list[str]:
    heard = result.intent.text or result.intent.command.value
    if result.outcome is Outcome.help:
        return [f"help in {result.mode.value} / {result.sub_state}:"] + [
            f"  {h.phrases[0]:<22} {h.description}" for h in result.help]
    if result.outcome is Outcome.rejected:
        return [f"✗ {heard}: {result.reason}"]
    return [f"✓ {heard} → {result.mode.value} / {result.sub_state}"]
