"""Two work cells on one broker do not see each other: each cell has its own accounts, which the broker's
ACL keeps to their cell."""

from shared import topics
from shared.commands import Command, Mode
from shared.messages import FsmState, Intent, IntentResult, IntentSource


def test_two_cells_share_a_broker_without_crosstalk(start_service, client):
    start_service("fsm", cell="cell1")
    start_service("fsm", cell="cell2")
    one = client("cell1").watch(topics.FSM_STATE, "fsm").watch(topics.FSM_RESULT, "fsm").start()
    two = client("cell2").watch(topics.FSM_STATE, "fsm").watch(topics.FSM_RESULT, "fsm").start()
    spy = client("cell2")
    everything_in_cell2 = []
    spy.bus._client.on_message = lambda c, u, m: everything_in_cell2.append(m.topic)
    spy.start()
    for pattern in ("nocode/v1/cell2/#", "nocode/v1/cell1/#", "nocode/v1/#"):  # cell2's accounts read cell2 only
        spy.bus._client.subscribe(pattern, qos=1)

    sent = one.bus.publish(topics.INTENT, Intent(command=Command.teaching_mode, source=IntentSource.keyboard))
    one.wait_for(IntentResult, lambda r: r.intent.header.seq == sent.seq)
    one.wait_for(FsmState, lambda s: s.mode is Mode.teaching)

    two.bus.publish(topics.INTENT, Intent(command=Command.playback_mode, source=IntentSource.keyboard))
    two.wait_for(FsmState, lambda s: s.mode is Mode.playback)
    assert all(s.mode is not Mode.teaching for s in two.of(FsmState)), "cell2 saw cell1's state"
    assert all(r.intent.command is not Command.teaching_mode for r in two.of(IntentResult))
    assert all(s.mode is not Mode.playback for s in one.of(FsmState)), "cell1 saw cell2's state"
    assert everything_in_cell2 and all(t.startswith("nocode/v1/cell2/") for t in everything_in_cell2)
