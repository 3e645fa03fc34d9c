"""Voice benchmark (make bench-voice): per engine, intent accuracy on clean, 10 dB and 5 dB synthetic
speech, wrong-command rate, false accepts on chatter and noise, latency from the endpoint to the intent
on the broker, and memory."""

from __future__ import annotations

import resource
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from services.voice.audio import read_wav
from services.voice.config import EngineConfig, EngineKind, VadConfig, VoiceSettings
from services.voice.engines import make_recognizer
from services.voice.nlu import Outcome, Understander
from services.voice.vad import Endpointer
from shared.commands import Command
from shared.config import load_settings
from shared.vocabulary import load_vocabulary
from testbed.bench import Metric, percentile
from testbed.voice.synth import RATE, VOICES, build, build_german, build_unseen

BENCH_VOICES = [VOICES[0], VOICES[1], VOICES[2], VOICES[4]]  # espeak us/gb, flite slt, piper joe


VAD = load_settings(VoiceSettings).vad  # what the service runs: config/voice.yaml
PRIME_S = 10.0


def _utterances(path: Path, vad: VadConfig, hold=None):
    """The clip's utterances, after the endpointer has heard the clip's background for PRIME_S (its lead-in
    before the speech, repeated): the service's endpointer runs for hours and knows the cell's noise, babble
    included, before anyone speaks to it. A clean clip's lead-in is digital silence, which no microphone
    gives: it is not repeated. hold(speech so far) → whether an utterance the babble rules would end goes on,
    as the service decides it (VoiceService._hold_if_more_may_follow); None: never held."""
    samples = read_wav(path)
    lead = samples[:int(0.45 * RATE)]
    if np.abs(lead).max(initial=0) > 0:
        samples = np.concatenate([np.resize(lead, int(PRIME_S * RATE)), samples])
    frames = (samples[i:i + 480] for i in range(0, len(samples) - 479, 480))
    endpointer = Endpointer(vad)
    kept = []
    for u in endpointer.utterances(frames, pauses=hold is not None):
        if u.ending and hold(u):
            endpointer.hold()
        if u.final and not u.too_long:  # too long: reported, never recognised
            kept.append(u)
    return kept


def allowed_sets() -> dict[str, set[Command]]:
    """For each command, the commands the FSM allows in the first state (breadth first from idle) where it
    is allowed: what the voice service matches against when the user says it."""
    from collections import deque

    from services.fsm.machine import Controller, NotAllowed

    found: dict[str, set[Command]] = {}
    queue, seen = deque([[]]), set()
    while queue:
        path = queue.popleft()
        controller = Controller()
        for step in path:
            controller.apply(step)
        key = (controller.mode, controller.sub_state)
        if key in seen:
            continue
        seen.add(key)
        allowed = set(controller.allowed_commands())
        for command in sorted(allowed):  # in order: the state each command is measured in is the same every run
            found.setdefault(command.value, allowed)
            probe = Controller()
            try:
                for step in path + [command]:
                    probe.apply(step)
            except NotAllowed:
                continue
            queue.append(path + [command])
    return found


def _score(engine_kind: EngineKind, clips, vocabulary) -> dict:
    recognizer = make_recognizer(EngineConfig(kind=engine_kind), vocabulary)
    understander = Understander(vocabulary, 0.5)
    vad = VAD
    allowed = allowed_sets()
    results = {}
    for clip in clips:
        outcome = "none"
        # chatter and noise are matched against every command: the hardest case for false accepts
        state = allowed.get(clip.expected)
        endings = {}  # spoken_to → (audio, transcript): an utterance not held ends with the same audio

        def hold(ending, state=state, endings=endings):
            t = recognizer.transcribe(ending.audio, understander.expected_phrases(state))
            endings[ending.spoken_to] = (ending.audio, t)
            return not t.no_speech and understander.may_go_on(t.text, state)

        for utt in _utterances(clip.path, vad, hold):
            audio, t = endings.get(utt.spoken_to, (None, None))
            if audio is None or not np.array_equal(audio, utt.audio):
                t = recognizer.transcribe(utt.audio, understander.expected_phrases(state))
            if t.no_speech or not t.text:
                continue
            if utt.held:  # as the service takes it (VoiceService.handle)
                u = understander.understand_held(t.text, t.confidence, state)
            else:
                u = understander.understand(t.text, t.confidence, state,
                                            closest=lambda phrases, t=t: recognizer.closest(t, phrases))
            understander.pending = None  # clips are independent
            if u.outcome in (Outcome.intent, Outcome.confirm):
                same_slots = all(abs(u.slots.get(k, -1) - v) < 1e-6 for k, v in clip.slots.items())
                outcome = "correct" if (u.command.value == clip.expected and same_slots) else "wrong"
                break
        results.setdefault(clip.condition, []).append(outcome)
    memory_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"results": results, "memory_mb": memory_mb, "recognizer": recognizer}


def _latency_ms(recognizer, clips, vocabulary) -> list[float]:
    """Endpoint → intent received from the real broker, through the service's own handler."""
    from services.voice.config import AudioConfig, AudioKind
    from services.voice.handlers import VoiceService
    from shared import topics
    from shared.bus import Bus
    from testbed.harness import LocalBroker, bus_settings

    latencies = []
    with tempfile.TemporaryDirectory() as tmp, LocalBroker.on_free_ports(Path(tmp)) as broker:
        settings = VoiceSettings(audio=AudioConfig(kind=AudioKind.file, path=clips[0].path, real_time=False))
        voice_bus = Bus(bus_settings(broker.files), "cell1", "voice", persistent=False)
        service = VoiceService(settings, voice_bus, recognizer=recognizer)
        arrived = threading.Event()
        listener = Bus(bus_settings(broker.files), "cell1", "cli", persistent=False)
        received = [0.0]

        def on_intent(msg, topic):
            received[0] = time.perf_counter()
            arrived.set()

        listener.subscribe(topics.INTENT, on_intent, publisher="voice")
        listener.start(wait_s=10)
        voice_bus.start(wait_s=10)
        for clip in clips:
            for utt in _utterances(clip.path, VAD):
                arrived.clear()
                ended = time.perf_counter()
                service.understander.pending = None
                heard = service.handle(utt.audio, ended)
                if heard is not None and heard.outcome.value == "intent" and arrived.wait(5):
                    latencies.append((received[0] - ended) * 1000)
        listener.close(publish_offline=False)
        voice_bus.close(publish_offline=False)
    return latencies


def run() -> list[Metric]:
    vocabulary = load_vocabulary()
    clips = build(vocabulary, voices=BENCH_VOICES, noise_clips=30)
    metrics: list[Metric] = []
    for kind in (EngineKind.whisper, EngineKind.pocketsphinx):
        prefix = "voice" if kind is EngineKind.whisper else f"voice.{kind.value}"
        scored = _score(kind, clips, vocabulary)
        r = scored["results"]
        commands = [o for c in ("clean", "10db", "5db") for o in r.get(c, [])]
        acc = {c: float(np.mean([o == "correct" for o in r[c]])) for c in ("clean", "10db", "5db")}
        false_accepts = sum(o != "none" for c in ("chatter", "noise") for o in r.get(c, []))
        print(f"  {kind.value}: clean {acc['clean']:.3f}  10 dB {acc['10db']:.3f}  5 dB {acc['5db']:.3f}  "
              f"wrong {np.mean([o == 'wrong' for o in commands]):.3f}  false accepts {false_accepts} "
              f"over {len(r.get('chatter', []))} chatter + {len(r.get('noise', []))} noise clips")
        metrics += [
            Metric(f"{prefix}.accuracy_clean", acc["clean"], "", ">= 0.98"),
            Metric(f"{prefix}.accuracy_10db", acc["10db"], "", ">= 0.95"),
            Metric(f"{prefix}.accuracy_5db", acc["5db"], ""),
            Metric(f"{prefix}.wrong_rate", float(np.mean([o == "wrong" for o in commands])), "", "<= 0.005"),
            Metric(f"{prefix}.false_accepts", float(false_accepts), "count", "<= 0"),
            Metric(f"{prefix}.memory_mb", scored["memory_mb"], "MB"),
        ]
        clean = [c for c in clips if c.condition == "clean"][:40]
        latencies = _latency_ms(scored["recognizer"], clean, vocabulary)
        if latencies:
            metrics += [Metric(f"{prefix}.latency_p50_ms", percentile(latencies, 50), "ms"),
                        Metric(f"{prefix}.latency_p95_ms", percentile(latencies, 95), "ms", "<= 500")]
    from testbed.voice.dialog import metrics as dialog_metrics

    return metrics + _unseen(vocabulary) + _german() + dialog_metrics()


def _german() -> list[Metric]:
    """The German vocabulary (config/vocabulary.de.yaml) with Whisper base, clip by clip like _unseen, on
    the German voices its wordings were not chosen with."""
    from shared.config import config_dir

    german = load_vocabulary(config_dir() / "vocabulary.de.yaml")
    r = _score(EngineKind.whisper, build_german(german), german)["results"]["clean"]
    accuracy = float(np.mean([o == "correct" for o in r]))
    print(f"  German (Whisper base): clean {accuracy:.3f}, wrong {np.mean([o == 'wrong' for o in r]):.3f}")
    return [Metric("voice.de_accuracy_clean", accuracy, ""),
            Metric("voice.de_wrong_rate", float(np.mean([o == "wrong" for o in r])), "")]


def _unseen(vocabulary) -> list[Metric]:
    """The default engine on voices never used for tuning (testbed/voice/synth.py EVALUATION_VOICES), clean and
    at 10 dB of pink, white and babble noise; chatter that uses command words, and babble and machine noise
    alone, matched against every command. Clip by clip, each in a state where its command is valid: not yet
    the real-time dialog through the processes."""
    clips = build_unseen(vocabulary)
    r = _score(EngineKind.whisper, clips, vocabulary)["results"]
    noisy = ("10db_pink", "10db_white", "10db_babble")
    acc = {c: float(np.mean([o == "correct" for o in r[c]])) for c in ("clean", *noisy)}
    commands = [o for c in ("clean", *noisy) for o in r[c]]
    stops = [o == "correct" for c in noisy for clip, o in zip([k for k in clips if k.condition == c], r[c])
             if clip.expected == "stop"]
    false_accepts = sum(o != "none" for c in ("chatter", "noise") for o in r.get(c, []))
    minutes = sum(_seconds(c.path) for c in clips if c.condition in ("chatter", "noise")) / 60
    print(f"  unseen voices: clean {acc['clean']:.3f}, 10 dB pink {acc['10db_pink']:.3f} white "
          f"{acc['10db_white']:.3f} babble {acc['10db_babble']:.3f}; stop at 10 dB {np.mean(stops):.3f} "
          f"({len(stops)}); false accepts {false_accepts} over {minutes:.1f} min of chatter and noise")
    return [
        Metric("voice.unseen_accuracy_clean", acc["clean"], "", ">= 0.98"),
        Metric("voice.unseen_accuracy_10db", float(np.mean([acc[c] for c in noisy])), "", ">= 0.95"),
        *[Metric(f"voice.unseen_accuracy_10db_{c.split('_')[1]}", acc[c], "") for c in noisy],
        Metric("voice.unseen_wrong_rate", float(np.mean([o == "wrong" for o in commands])), "", "<= 0.002"),
        Metric("voice.unseen_false_accepts", float(false_accepts), "count", "<= 0"),
        Metric("voice.unseen_chatter_and_noise_minutes", minutes, "min"),
        Metric("voice.unseen_stop_recall_10db", float(np.mean(stops)), "", ">= 0.99"),
    ]


def _seconds(path: Path) -> float:
    return len(read_wav(path)) / RATE
