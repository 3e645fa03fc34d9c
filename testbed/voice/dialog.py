"""A worker's session as a real-time dialog: the broker, the FSM and the voice service run as processes; a
simulated user speaks the session's commands (in the order a worker gives them, the wordings cycled) into the
voice service's named pipe at a microphone's pace, over background noise that never stops. Like a person,
the user answers the service's yes/no questions (yes only to the command they meant) and repeats a command
the cell did not take (no answer, or a refusal) up to twice.

Scored per command the user gave while it was valid in the state the cell was in: right when the FSM got
that command (and its value); a wrong action is any command the FSM accepted that the user did not give.
Latency is from the true end of speech in the audio (the last loud sample, as it went into the pipe) to the
`fsm/result` received.

python -m testbed.voice.dialog [SESSIONS_PER_CONDITION]   (merges its figures into build/bench.json)
"""

from __future__ import annotations

import json
import os
import queue
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from shared import topics
from shared.bus import Bus
from shared.config import REPO_ROOT
from shared.messages import FsmState, IntentResult, Outcome, Utterance, UtteranceOutcome
from shared.vocabulary import Vocabulary, load_vocabulary
from testbed.harness import ProcessCell, ServiceProcess
from testbed.voice.synth import CACHE, EVALUATION_VOICES, RATE, noise, phrase_set, read_wav, speak

FRAME = RATE * 30 // 1000  # samples the speaker writes at a time, as a microphone driver would
CONDITIONS = {"clean": None, "10db_pink": "pinknoise", "10db_white": "whitenoise", "10db_babble": "babble"}
SNR_DB = 10.0
ANSWER_WAIT_S = 6.0  # a person waits this long after speaking before trying again
PAUSE_S = 0.8  # between an answer and the next command
LOG_DIR = REPO_ROOT / "build" / "dialog"

# What a worker says in one session (63 commands): teach a few points and a path, undo one, look around in
# teleoperation, play the program back with its parameters, and the calibration mode entered and left.
SESSION = [
    "help", "teaching_mode", "take_point", "take_point", "take_point", "begin", "end", "delete",
    "take_point", "take_point", "begin", "end", "help", "home",
    "teleoperation_mode", "only_x", "lock", "switch", "switch", "unlock", "only_y", "lock", "stop", "only_z",
    "axes_xy", "axes_xz", "axes_yz", "lock", "switch", "all_axes", "unlock", "home",
    "playback_mode", "set_speed", "set_acceleration", "set_blend", "dry_run", "play", "stop", "set_speed",
    "set_blend", "play", "stop", "home",
    "robot_calibration_mode", "stop", "home",
    "teaching_mode", "take_point", "take_point", "delete", "begin", "end", "home",
    "teleoperation_mode", "lock", "unlock", "home", "playback_mode", "play", "stop", "home", "help",
]


@dataclass
class Said:
    command: str
    text: str
    valid: bool  # allowed in the state the cell was in when the user began
    attempts: int = 0
    outcome: str = "missed"  # right / wrong / refused (valid, the cell did not take it) / missed / not_valid
    latency_ms: float | None = None
    heard: list[str] = field(default_factory=list)


class Speaker(threading.Thread):
    """Writes the microphone's signal into the pipe at real-time pace: the background, with speech added."""

    def __init__(self, fifo: Path, background: np.ndarray | None):
        super().__init__(daemon=True, name="speaker")
        self.fifo, self.background = fifo, background
        self.speech: queue.Queue = queue.Queue()
        self.closing = threading.Event()

    def say(self, samples: np.ndarray) -> float:
        """Blocks until the speech went into the pipe; returns the UNIX time of its end of speech."""
        done: queue.Queue = queue.Queue()
        self.speech.put((samples.astype(np.float64), _speech_end(samples), done))
        return done.get()

    def run(self) -> None:
        with open(self.fifo, "wb", buffering=0) as pipe:  # blocks until the voice service opens its end
            started, k = time.monotonic(), 0
            current, end, done, pos = None, 0, None, 0
            while not self.closing.is_set():
                chunk = np.zeros(FRAME) if self.background is None else \
                    self.background[np.arange(k * FRAME, (k + 1) * FRAME) % len(self.background)]
                if current is None and not self.speech.empty():
                    current, end, done = self.speech.get()
                    pos = 0
                ended_here = None
                if current is not None:
                    piece = current[pos:pos + FRAME]
                    chunk[:len(piece)] += piece
                    if pos <= end < pos + FRAME:
                        ended_here = end - pos  # the last loud sample is in this chunk
                    pos += FRAME
                delay = started + (k + 1) * FRAME / RATE - time.monotonic()  # the chunk is complete then
                if delay > 0:
                    time.sleep(delay)
                pipe.write(np.clip(chunk, -32768, 32767).astype("<i2").tobytes())
                if ended_here is not None:
                    done.put(time.time() - (FRAME - ended_here) / RATE)
                if current is not None and pos >= len(current):
                    current = None
                k += 1


def _speech_end(samples: np.ndarray) -> int:
    """Index of the last sample of speech: the last 10 ms window within 40 dB of the loudest one."""
    x = samples.astype(np.float64)
    n = len(x) // 160
    energy = (x[:n * 160].reshape(n, 160) ** 2).mean(axis=1)
    loud = np.nonzero(energy > energy.max() * 1e-4)[0]
    return int((loud[-1] + 1) * 160 - 1)


def spoken(voice: tuple, text: str) -> np.ndarray:
    """The voice saying text, synthesised the first time only."""
    engine, name, speed = voice
    path = CACHE / "dialog" / f"{engine}_{name}_{speed}" / f"{text.replace(' ', '_')}.wav"
    return read_wav(path if path.exists() else speak(text, engine, name, speed, path))


class SimulatedUser:
    def __init__(self, cell: ProcessCell, speaker: Speaker, voice: tuple, vocabulary: Vocabulary):
        self.speaker, self.voice, self.vocabulary = speaker, voice, vocabulary
        self.events: queue.Queue = queue.Queue()
        self.state: FsmState | None = None
        self.state_changed = threading.Event()
        self.wrong_actions: list[str] = []
        self.latencies: list[float] = []
        self.wanted: tuple[str, dict] | None = None
        self.bus = Bus(cell.bus_settings, "cell1", "cli", persistent=False)
        self.bus.subscribe(topics.FSM_STATE, self._on_state, publisher="fsm")
        self.bus.subscribe(topics.FSM_RESULT, lambda m, t: self.events.put((time.time(), m)), publisher="fsm")
        self.bus.subscribe(topics.UTTERANCE, lambda m, t: self.events.put((time.time(), m)), publisher="voice")
        self.bus.start(wait_s=15)
        self.phrases: dict[str, list[tuple[str, dict]]] = {}
        for text, command, slots in phrase_set(vocabulary):
            self.phrases.setdefault(command, []).append((text, slots))
        self.phrases["yes"] = [(p, {}) for p in vocabulary.confirm.yes]
        self.phrases["no"] = [(p, {}) for p in vocabulary.confirm.no]
        self.turn: dict[str, int] = {}

    def _on_state(self, state: FsmState, _topic: str) -> None:
        self.state = state
        self.state_changed.set()

    def next_wording(self, command: str) -> tuple[str, dict]:
        options = self.phrases[command]
        i = self.turn.get(command, 0)
        self.turn[command] = i + 1
        return options[i % len(options)]

    def give(self, command: str) -> Said:
        text, slots = self.next_wording(command)
        allowed = {c.value for c in self.state.allowed_commands} if self.state else set()
        said = Said(command, text, command in allowed)
        for attempt in range(1, 4 if said.valid else 2):
            said.attempts = attempt
            if attempt > 1:  # a person says it another way (the synthetic voice would say it the same)
                text, slots = self.next_wording(command)
            if self._attempt(said, text, command, slots):
                break
        if not said.valid:
            said.outcome = "not_valid" if said.outcome != "wrong" else "wrong"
        return said

    def _attempt(self, said: Said, text: str, command: str, slots: dict) -> bool:
        """True when the exchange is over (the command done, or refused by the FSM itself)."""
        _drain(self.events)
        self.state_changed.clear()
        end = self.speaker.say(spoken(self.voice, text))
        deadline = time.time() + ANSWER_WAIT_S
        while True:
            try:
                at, msg = self.events.get(timeout=max(deadline - time.time(), 0.01))
            except queue.Empty:
                return False  # nothing came back: say it again
            if isinstance(msg, Utterance):
                # when it came after the true end of speech, and how much of that was recognition (the
                # service's own endpoint → publish): the rest is endpointing
                said.heard.append(f"{msg.text!r} {msg.outcome.value} {msg.reason}".strip()
                                  + f" [{1000 * (at - end):.0f} ms after the speech, {1000 * msg.latency_s:.0f} after"
                                    " the endpoint]")
                if msg.outcome is UtteranceOutcome.confirm:  # yes only to what the user meant
                    meant = msg.command is not None and msg.command.value == command
                    answer, _ = self.next_wording("yes" if meant else "no")
                    end = self.speaker.say(spoken(self.voice, answer))
                    deadline = time.time() + ANSWER_WAIT_S
                elif msg.outcome in (UtteranceOutcome.rejected, UtteranceOutcome.cancelled):
                    return False  # not understood, refused, or the question was about another command
                continue
            if isinstance(msg, IntentResult):
                got = (msg.intent.command.value, dict(msg.intent.slots))
                if got[0] == command and all(abs(got[1].get(k, -1) - v) < 1e-6 for k, v in slots.items()):
                    said.outcome = "right" if msg.outcome is not Outcome.rejected else "refused_by_fsm"
                    if msg.outcome is not Outcome.rejected:
                        self.latencies.append(1000 * (at - end))
                        said.latency_ms = 1000 * (at - end)
                    self._settle()
                    return True
                if msg.outcome is Outcome.accepted:
                    said.outcome = "wrong"
                    self.wrong_actions.append(f"said {text!r}, the cell did {got[0]} {got[1] or ''}".strip())
                    self._settle()
                    return True
                said.heard.append(f"fsm refused {got[0]}: {msg.reason}")
                return False

    def _settle(self) -> None:
        """Give the FSM's new state time to arrive (the user looks at the screen), then pause."""
        self.state_changed.wait(1.0)
        time.sleep(PAUSE_S)

    def close(self) -> None:
        self.bus.close(publish_offline=False)


def _drain(q: queue.Queue) -> None:
    while not q.empty():
        q.get_nowait()


def _background(kind: str | None, voice: tuple, seconds: float, seed: int) -> np.ndarray | None:
    """The noise at SNR_DB under the voice's speech level (its loud parts, over the session's wordings)."""
    if kind is None:
        return None
    speech = np.concatenate([spoken(voice, t).astype(np.float64) for t in ("stop", "teaching mode", "take point")])
    rms = np.sqrt(np.mean(speech[np.abs(speech) > 0.02 * np.abs(speech).max()] ** 2))
    return noise(kind, seconds, seed) * rms / 10 ** (SNR_DB / 20)


def run_session(condition: str, voice: tuple, seed: int, echo=print) -> dict:
    vocabulary = load_vocabulary()
    with tempfile.TemporaryDirectory() as tmp:
        fifo = Path(tmp) / "microphone"
        os.mkfifo(fifo)
        cell = ProcessCell(Path(tmp))
        cell.start(["fsm"], {})
        try:
            voice_proc = ServiceProcess("voice", cell.broker.files, env={
                "NOCODE_AUDIO__KIND": "pipe", "NOCODE_AUDIO__PATH": str(fifo)}).start()
            cell.procs.append(voice_proc)
            background = _background(CONDITIONS[condition], voice, 60.0, seed)
            speaker = Speaker(fifo, background)
            speaker.start()
            voice_proc.wait_online(timeout_s=120)
            user = SimulatedUser(cell, speaker, voice, vocabulary)
            try:
                user.state_changed.wait(10)
                time.sleep(10.0)  # the background heard first, as on a shop floor
                said = [user.give(c) for c in SESSION]
            finally:
                speaker.closing.set()
                user.close()
        finally:
            cell.__exit__()
    valid = [s for s in said if s.valid]
    result = {"condition": condition, "voice": list(voice), "said": [asdict(s) for s in said],
              "right": sum(s.outcome == "right" for s in valid), "valid": len(valid),
              "first_try": sum(s.outcome == "right" and s.attempts == 1 for s in valid),
              "wrong_actions": user.wrong_actions, "latencies_ms": user.latencies}
    echo(f"  dialog {condition} {voice[0]} {voice[1]}: {result['right']}/{result['valid']} right "
         f"({result['first_try']} first time), {len(user.wrong_actions)} wrong action(s)"
         + (f": {'; '.join(user.wrong_actions)}" if user.wrong_actions else ""))
    return result


def metrics(sessions_per_condition: int = 2, echo=print) -> list:
    from testbed.bench import Metric, percentile

    LOG_DIR.mkdir(parents=True, exist_ok=True)
    results = []
    for c, condition in enumerate(CONDITIONS):
        for s in range(sessions_per_condition):
            voice = EVALUATION_VOICES[(c + s) % len(EVALUATION_VOICES)]
            results.append(run_session(condition, voice, seed=100 * c + s, echo=echo))
            (LOG_DIR / f"{condition}-{s}.json").write_text(json.dumps(results[-1], indent=1))
    out = []
    for condition in CONDITIONS:
        mine = [r for r in results if r["condition"] == condition]
        out.append(Metric(f"voice.dialog_accuracy_{condition}",
                          sum(r["right"] for r in mine) / max(sum(r["valid"] for r in mine), 1), ""))
    wrong = sum(len(r["wrong_actions"]) for r in results)
    out += [Metric("voice.dialog_wrong_actions", float(wrong), "count", "<= 0"),
            Metric("voice.dialog_sessions_without_wrong_action",
                   float(np.mean([not r["wrong_actions"] for r in results])), "", ">= 1"),
            Metric("voice.dialog_sessions", float(len(results)), "count")]
    clean = [ms for r in results if r["condition"] == "clean" for ms in r["latencies_ms"]]
    if clean:
        out += [Metric("voice.end_of_speech_to_result_p50_ms", percentile(clean, 50), "ms"),
                Metric("voice.end_of_speech_to_result_p95_ms", percentile(clean, 95), "ms", "<= 500")]
    return out


if __name__ == "__main__":
    from testbed.bench import merge_into_json, table

    found = metrics(int(sys.argv[1]) if len(sys.argv) > 1 else 2)
    print(table(found))
    merge_into_json(found)
