"""The voice service: audio → utterances → transcripts → intents (on voice/intent) and every utterance
heard (on voice/utterance). Listens to the FSM's state to know which commands make sense now."""

from __future__ import annotations

import itertools
import logging
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor

from services.voice.audio import AudioError, open_source
from services.voice.config import VoiceSettings
from services.voice.engines import EngineError, Recognizer, make_recognizer
from services.voice.nlu import Outcome, Understander
from services.voice.vad import Endpointer
from shared import topics
from shared.bus import Bus
from shared.commands import Command
from shared.config import ConfigError
from shared.messages import (
    ErrorReport,
    FsmState,
    Intent,
    IntentSource,
    PlaybackProgress,
    TalkButton,
    Utterance,
    UtteranceOutcome,
)
from shared.refusals import not_available
from shared.vocabulary import load_vocabulary

log = logging.getLogger(__name__)


class VoiceService:
    def __init__(self, settings: VoiceSettings, bus: Bus, recognizer: Recognizer | None = None):
        self.settings, self.bus = settings, bus
        self.vocabulary = load_vocabulary()
        try:
            self.source = open_source(settings.audio, on_error=self._bad_audio)
            self.recognizer = recognizer or make_recognizer(settings.engine, self.vocabulary)
        except (AudioError, EngineError) as exc:
            raise ConfigError(str(exc)) from None
        self.understander = Understander(self.vocabulary, settings.min_confidence, settings.confirm_timeout_s)
        self.endpointer = Endpointer(settings.vad, settings.audio.sample_rate)
        self.allowed: set[Command] | None = None
        self.state: FsmState | None = None
        self.stopping = threading.Event()
        # one recognition at a time, off the audio thread: a pause's guess runs while the hangover is counted
        self.recognising = ThreadPoolExecutor(1, thread_name_prefix="recognise")
        self.guess: tuple[float, list[str], Future] | None = None  # (end of speech, phrases, transcript)
        self.thread = threading.Thread(target=self._run, name="voice", daemon=True)
        self.bus.subscribe(topics.FSM_STATE, self.on_state, publisher="fsm")
        self.bus.subscribe(topics.PLAYBACK_PROGRESS, self.on_playback, publisher="playback")
        for source in topics.TALK.publishers:
            self.bus.subscribe(topics.TALK, self.on_talk, publisher=source)

    def start(self) -> None:
        self.thread.start()

    def stop(self) -> None:
        self.stopping.set()
        self.thread.join(5)
        self.recognising.shutdown(wait=False, cancel_futures=True)

    def on_state(self, state: FsmState, topic: str) -> None:
        if self.state is not None and state.mode is not self.state.mode:
            self.understander.forget_question()  # "delete?" asked in teaching does not apply in idle
        self.state = state
        self.allowed = set(state.allowed_commands)

    def on_playback(self, progress: PlaybackProgress, topic: str) -> None:
        self.understander.programs = list(progress.programs)

    def _refusal(self, command: Command) -> str | None:
        state = self.state
        if state is None:
            return None
        return not_available(self.vocabulary, command, state.mode, state.sub_state, state.allowed_commands)

    def on_talk(self, talk: TalkButton, topic: str) -> None:
        if self.settings.vad.push_to_talk:
            self.endpointer.listening = talk.pressed

    def _bad_audio(self, reason: str) -> None:
        log.warning("skipped audio: %s", reason)
        self.bus.publish(topics.ERROR, ErrorReport(service="voice", topic="audio", reason=reason))

    def _run(self) -> None:
        try:
            # the stop is checked per frame: with push-to-talk released no utterance comes to check it on
            frames = itertools.takewhile(lambda _frame: not self.stopping.is_set(),
                                         self.source.frames(self.settings.vad.frame_ms))
            for utterance in self.endpointer.utterances(frames, lambda: self.source.started_at, pauses=True):
                if self.stopping.is_set():
                    return
                if utterance.early:
                    self._end_early(utterance)
                    continue
                if utterance.ending:
                    self._hold_if_more_may_follow(utterance)
                    continue
                if not utterance.final:
                    self._guess(utterance)
                    continue
                if utterance.too_long:
                    self._too_noisy(utterance)
                    continue
                self.handle(utterance.audio, utterance.ended_at, (utterance.spoken_from, utterance.spoken_to),
                            held=utterance.held)
        except AudioError as exc:
            self._bad_audio(str(exc))
        log.info("%s ended", self.source.description)

    def _guess(self, pause) -> None:
        """Recognise the speech so far while the hangover decides whether it ended. A newer pause replaces
        an older guess that has not started yet (in babble they would pile up)."""
        if self.guess is not None:
            self.guess[2].cancel()  # no-op once it runs: the recogniser finishes it first
        phrases = self.understander.expected_phrases(self.allowed)
        self.guess = (pause.spoken_to, phrases, self.recognising.submit(self.recognizer.transcribe, pause.audio,
                                                                        phrases, True))

    def _end_early(self, silent) -> None:
        """Before the hangover: the utterance ends here if the pause's recognition of this speech is a whole
        command said exactly that no other phrase allowed now goes on from. That recognition is waited for
        (it started at the pause; the audio meanwhile waits in the source's buffer, its times kept), so what
        ends early depends on what was said, not on how busy the machine is."""
        transcript = self._decided_guess(silent.spoken_to)
        if transcript is not None and not transcript.no_speech \
                and self.understander.whole_command(transcript.text, self.allowed):
            self.endpointer.end_here()
            self.handle(silent.audio, silent.ended_at, (silent.spoken_from, silent.spoken_to))

    def _hold_if_more_may_follow(self, ending) -> None:
        """Where the babble rules would end the utterance: it is held open if its speech so far is a command
        another allowed one goes on from, so that 'only x' cut from 'only x and z' by the babble's pause is
        not obeyed. The pause's recognition is used when it is no speech or a whole command (nothing is held:
        the end uses it as it would have); otherwise the speech is recognised again on its own audio here,
        and the hold and the end, held in vain or not, use that. Why: the pause's audio, its last 90 ms
        repeated, is heard worse than the speech alone: for an espeak 'only x' it gave 'only y, z only, y'
        (no command) on one machine and 'only y, y' ('only y', which may go on) on another, whose int8
        arithmetic differs; the speech alone gave 'only x' on both."""
        understander = self.understander
        transcript = self._decided_guess(ending.spoken_to)
        if transcript is None or not (transcript.no_speech
                                      or understander.whole_command(transcript.text, self.allowed)):
            phrases, recognised = self._recognise_now(ending.audio)
            self.guess = (ending.spoken_to, phrases, recognised)
            transcript = recognised.result()
        if not transcript.no_speech and understander.may_go_on(transcript.text, self.allowed):
            self.endpointer.hold()

    def _decided_guess(self, spoken_to: float):
        """The pause's recognition (waited for) of the speech that ended at spoken_to, if no speech came after
        that pause, the same phrases still apply and it decided; else None."""
        guess = self.guess
        if guess is None or guess[0] != spoken_to or guess[1] != self.understander.expected_phrases(self.allowed):
            return None
        transcript = guess[2].result()
        return transcript if transcript.decided else None

    def _recognise_now(self, audio) -> tuple[list[str] | None, Future]:
        """The audio recognised with the phrases that apply now (a guess not started yet is stale: cancelled,
        not recognised for nothing); the phrases, and the transcript to come."""
        if self.guess is not None:
            self.guess[2].cancel()
        phrases = self.understander.expected_phrases(self.allowed)
        return phrases, self.recognising.submit(self.recognizer.transcribe, audio, phrases)

    def _transcript(self, audio, spoken: tuple[float, float] | None):
        """The guess made at the pause when it applies (see _decided_guess); else now."""
        transcript = self._decided_guess(spoken[1]) if spoken is not None else None
        if transcript is None:
            transcript = self._recognise_now(audio)[1].result()
        self.guess = None
        return transcript

    def handle(self, audio, ended_at: float, spoken: tuple[float, float] | None = None,
               held: bool = False) -> Utterance | None:
        """spoken: UNIX times the speech started and ended (None: unknown, the intent's stamp stands). held:
        it was held open in babble (vad.Utterance.held): see Understander.understand_held."""
        transcript = self._transcript(audio, spoken)
        if transcript.no_speech or not transcript.text:
            return None  # noise: nothing to show
        if held:
            understood = self.understander.understand_held(transcript.text, transcript.confidence, self.allowed,
                                                           self._refusal)
        else:
            understood = self.understander.understand(transcript.text, transcript.confidence, self.allowed,
                                                      self._refusal, closest=self._closest_to(transcript))
        if understood.outcome is Outcome.intent:
            self.bus.publish(topics.INTENT, Intent(command=understood.command, slots=understood.slots,
                                                   source=IntentSource.voice, confidence=understood.confidence,
                                                   text=transcript.text[:500],
                                                   given_at=spoken[0] if spoken else None,
                                                   given_until=spoken[1] if spoken else None))
        heard = Utterance(text=transcript.text[:500], outcome=UtteranceOutcome(understood.outcome.value),
                          command=understood.command, slots=understood.slots,
                          confidence=min(max(understood.confidence, 0.0), 1.0), reason=understood.reason,
                          engine=self.recognizer.name, latency_s=max(time.perf_counter() - ended_at, 0.0))
        self.bus.publish(topics.UTTERANCE, heard)
        return heard

    def _closest_to(self, transcript):
        """The understander's question 'which of these phrases is this audio?', asked of the recogniser in
        its thread (one recognition at a time)."""
        return lambda phrases: self.recognising.submit(self.recognizer.closest, transcript, phrases).result()

    def _too_noisy(self, utterance) -> None:
        """Speech that never ended (babble, a radio) or ran past max_utterance_s: said, not swallowed."""
        reason = (f"too noisy to understand: sound went on for {utterance.speech_ms / 1000:.0f} s without a pause; "
                  "speak closer to the microphone, or use the GUI's buttons")
        log.info(reason)
        self.bus.publish(topics.UTTERANCE, Utterance(
            text="", outcome=UtteranceOutcome.rejected, confidence=0.0, reason=reason, engine=self.recognizer.name,
            latency_s=max(time.perf_counter() - utterance.ended_at, 0.0)))
