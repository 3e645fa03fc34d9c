"""The language understanding layer: normalisation, synonyms, slots, state filtering, confirmation."""

import pytest

from services.voice.nlu import FUZZY_MIN, Outcome, Understander, _alike, words_to_numbers
from shared.commands import Command as C
from shared.vocabulary import load_vocabulary

TEACHING = {C.help, C.home, C.calibrate, C.take_point, C.begin, C.delete}
PLAYBACK = {C.help, C.home, C.load, C.set_speed, C.set_acceleration, C.set_blend, C.dry_run, C.play, C.stop}


@pytest.fixture
def nlu():
    return Understander(load_vocabulary(), min_confidence=0.5)


@pytest.mark.parametrize("heard,command,slots", [
    ("Take point.", C.take_point, {}),
    ("Get point!", C.take_point, {}),
    ("okay, take point please", C.take_point, {}),
    ("Begin spline.", C.begin, {}),
    ("Calibrate finger", C.calibrate, {}),
    ("begin, begin.", C.begin, {}),
    ("take point, take point, take point.", C.take_point, {}),
])
def test_teaching_phrases_and_synonyms(nlu, heard, command, slots):
    u = nlu.understand(heard, 0.9, TEACHING)
    assert (u.outcome, u.command, u.slots) == (Outcome.intent, command, slots)


@pytest.mark.parametrize("heard,value,unit,command", [
    ("Set speed fifty percent.", 50.0, "percent", C.set_speed),
    ("speed twenty five %", 25.0, "percent", C.set_speed),
    ("Set speed 75%.", 75.0, "percent", C.set_speed),
    ("blend radius five millimeters", 5.0, "mm", C.set_blend),
    ("set acceleration one hundred percent", 100.0, "percent", C.set_acceleration),
])
def test_slots_from_words_and_digits(nlu, heard, value, unit, command):
    u = nlu.understand(heard, 0.9, PLAYBACK)
    assert u.outcome is Outcome.intent and u.command is command and u.slots == {"value": value, "unit": unit}


def test_out_of_range_slot_is_refused_with_the_allowed_range(nlu):
    u = nlu.understand("speed two hundred percent", 0.95, PLAYBACK)
    assert u.outcome is Outcome.rejected and "allowed 1-100 percent" in u.reason


@pytest.mark.parametrize("heard", ["yeah", "done", "the weather is nice today", "", "hmm"])
def test_known_confusions_and_chatter_are_rejected_not_guessed(nlu, heard):
    # Whisper hears "get" as "yeah" and "home" as "done": those must not become other commands
    u = nlu.understand(heard, 0.9, TEACHING)
    assert u.outcome is Outcome.rejected


def test_commands_of_another_state_are_refused(nlu):
    u = nlu.understand("play", 0.9, TEACHING)
    assert u.outcome is Outcome.rejected and "not available now" in u.reason


def test_a_poor_fuzzy_match_with_low_engine_confidence_asks_to_repeat(nlu):
    assert nlu.understand("tape point", 0.9, TEACHING).outcome is Outcome.intent
    u = nlu.understand("tape point", 0.05, TEACHING)
    assert u.outcome is Outcome.rejected and "please repeat" in u.reason


def test_destructive_command_waits_for_yes(nlu):
    asked = nlu.understand("delete", 0.9, TEACHING)
    assert asked.outcome is Outcome.confirm and "say 'yes'" in asked.reason
    done = nlu.understand("Yes.", 0.9, TEACHING)
    assert (done.outcome, done.command) == (Outcome.intent, C.delete)
    nlu.understand("delete last", 0.9, TEACHING)
    kept = nlu.understand("no", 0.9, TEACHING)
    assert kept.outcome is Outcome.cancelled
    assert nlu.understand("yes", 0.9, TEACHING).outcome is Outcome.rejected, "no question is open any more"


def test_numbers():
    numbers = load_vocabulary().numbers
    assert words_to_numbers(["set", "speed", "twenty", "five", "percent"], numbers) == ["set", "speed", "25", "percent"]
    assert words_to_numbers(["two", "hundred"], numbers) == ["200"]
    assert words_to_numbers(["one", "hundred", "and", "five"], numbers) == ["105"]


IDLE = {C.help, C.home, C.teaching_mode, C.teleoperation_mode, C.playback_mode, C.robot_calibration_mode}
TELEOP = {C.help, C.home, C.lock, C.unlock, C.switch, C.only_x, C.only_y, C.only_z, C.axes_xy, C.axes_xz,
          C.axes_yz, C.all_axes, C.joint, C.stop}


@pytest.mark.parametrize("heard,allowed", [
    ("hand me the calibration sheet", IDLE),  # started the robot calibration (the robot moves)
    ("load the pallet onto the truck", PLAYBACK),  # loaded a program "pallet onto truck"
    ("can you stop by later", PLAYBACK),
    ("take a point of view", TEACHING),
    ("play the radio", PLAYBACK),
    ("the end of the shift", TEACHING | {C.end}),
    ("switch the light off", TELEOP),
])
def test_chatter_that_uses_command_words_is_not_obeyed(nlu, heard, allowed):
    nlu.programs = ["weld seam", "glue bead"]
    u = nlu.understand(heard, 0.95, allowed)
    assert u.outcome is Outcome.rejected, f"{heard!r} → {u.command}"


def test_a_program_is_loaded_only_by_a_name_that_is_saved(nlu):
    nlu.programs = ["weld seam", "glue bead"]
    u = nlu.understand("load glue bead", 0.9, PLAYBACK)
    assert (u.outcome, u.command, u.slots) == (Outcome.intent, C.load, {"name": "glue bead"})
    u = nlu.understand("load program pallet", 0.9, PLAYBACK)
    assert u.outcome is Outcome.rejected and "no program called 'pallet'" in u.reason and "'weld seam'" in u.reason
    # no name: the newest program, in place of what is loaded and its settings; asked back ("play" was heard as
    # "load" once)
    u = nlu.understand("load", 0.9, PLAYBACK)
    assert u.outcome is Outcome.confirm and "newest program" in u.reason
    assert (nlu.understand("yes", 0.9, PLAYBACK).outcome, nlu.pending) == (Outcome.intent, None)
    nlu.understand("Load.", 0.9, PLAYBACK)
    assert nlu.understand("no", 0.9, PLAYBACK).outcome is Outcome.cancelled
    nlu.programs = None
    u = nlu.understand("load glue bead", 0.9, PLAYBACK)
    assert u.outcome is Outcome.rejected and "not known yet" in u.reason


@pytest.mark.parametrize("said,heard,allowed", [
    ("unlock", "lock", TELEOP),  # 'lock' is not a phrase: a misheard unlock never starts following the hand
    ("halt", "help", PLAYBACK),  # 'halt' is not a phrase: 'help' is only ever help
])
def test_the_pairs_heard_for_each_other_are_no_longer_both_phrases(nlu, said, heard, allowed):
    vocab = load_vocabulary()
    phrases = {p for e in vocab.commands.values() for p in e.phrases}
    assert not {said, heard} <= phrases
    u = nlu.understand(heard, 0.95, allowed)
    assert u.command is not C.lock or u.outcome is not Outcome.intent


def test_no_phrase_is_heard_as_another_commands_phrase():
    """Every phrase, said exactly, is its own command; and no phrase of one command is near enough to
    another's to be taken for it when misheard by a letter."""
    vocab = load_vocabulary()
    nlu = Understander(vocab, min_confidence=0.5)
    for command, entry in vocab.commands.items():
        for phrase in entry.phrases:
            u = nlu.understand(phrase + (" 5" if entry.slot else ""), 0.9, None)
            nlu.forget_question()
            assert u.command is command, f"{phrase!r} → {u.command}"
            for other, other_entry in vocab.commands.items():
                if other is command:
                    continue
                for other_phrase in other_entry.phrases:
                    assert _alike(phrase, other_phrase) < FUZZY_MIN, f"{phrase!r} is like {other_phrase!r}"


@pytest.mark.parametrize("heard,command,allowed", [
    ("playback mod", C.playback_mode, IDLE),
    ("lock hands", C.lock, TELEOP),
    ("plays", C.play, PLAYBACK),
])
def test_a_command_that_moves_the_robot_or_the_mode_is_asked_back_when_heard_nearly(nlu, heard, command,
                                                                                     allowed):
    asked = nlu.understand(heard, 0.95, allowed)
    assert (asked.outcome, asked.command) == (Outcome.confirm, command)
    assert "did you mean" in asked.reason
    assert (nlu.understand("yes", 0.9, allowed).command, nlu.pending) == (command, None)
    exact = nlu.understand(load_vocabulary().spoken(command), 0.9, allowed)
    assert (exact.outcome, exact.command) == (Outcome.intent, command), "the exact phrase is obeyed at once"


def test_stop_is_never_asked_back(nlu):
    for heard in ("stop", "Stop!", "stop robot", "stop, stop", "stops"):
        u = nlu.understand(heard, 0.6, PLAYBACK)
        assert (u.outcome, u.command) == (Outcome.intent, C.stop), heard


def test_an_open_question_ends_with_the_next_command_or_a_mode_change(nlu):
    assert nlu.understand("delete", 0.9, TEACHING).outcome is Outcome.confirm
    assert nlu.understand("home", 0.9, TEACHING).command is C.home
    assert nlu.understand("yes", 0.9, IDLE).outcome is Outcome.rejected, "'home' ended the question"
    assert nlu.understand("delete", 0.9, TEACHING).outcome is Outcome.confirm
    nlu.forget_question()  # the voice service does this when the FSM's mode changes
    assert nlu.understand("yes", 0.9, IDLE).outcome is Outcome.rejected


def test_a_refusal_says_what_to_say_in_the_users_words(nlu):
    from shared.commands import Mode
    from shared.refusals import not_available

    vocab = load_vocabulary()
    u = nlu.understand("set speed fifty percent", 0.9, TEACHING,
                       lambda c: not_available(vocab, c, Mode.teaching, "ready", sorted(TEACHING)))
    assert u.outcome is Outcome.rejected
    assert "'set speed' is not available in teaching mode (ready)" in u.reason and "set_speed" not in u.reason
    u = nlu.understand("playback mode", 0.9, TEACHING,
                       lambda c: not_available(vocab, c, Mode.teaching, "ready", sorted(TEACHING)))
    assert "say 'home' to leave this mode first" in u.reason and "'take point'" in u.reason


def test_a_phrase_heard_twice_is_one_command_and_other_sequences_are_not_folded(nlu):
    assert nlu.normalise("Release hand, release hand,") == "release hand"
    assert nlu.normalise("take take point") == "take point"
    assert nlu.normalise("take point take it easy") == "take point take it easy"
    u = nlu.understand("x and y, and y", 0.9, {C.axes_xy, C.help})
    assert u.outcome is Outcome.rejected


def test_a_loop_the_end_of_the_audio_cut_short_is_the_phrase_once(nlu):
    """A clean dialog session heard 'set blend five millimeters' as 'set blend 5 mm, set blend,' and 'set blend
    5 mm, set blend 5 mm, set': the phrase, its last repetition cut off where the audio ended."""
    for heard in ("set blend 5 mm, set blend,", "set blend 5 mm, set blend 5 mm, set", "take point, take"):
        u = nlu.understand(heard, 0.9, PLAYBACK | TEACHING)
        assert u.outcome is Outcome.intent and u.command in (C.set_blend, C.take_point), heard
    assert nlu.understand("set blend 5 mm, set blend,", 0.9, PLAYBACK).slots == {"value": 5.0, "unit": "mm"}
    for heard in ("set blend 5 mm, set blend 5 mm, set blend 5 mm, set",  # four times: a loop
                  "only y and z, only x",  # not the same phrase again (a babble session, said: "y and z")
                  "x and y, and y"):
        u = nlu.understand(heard, 0.9, PLAYBACK | {C.axes_xy, C.axes_yz, C.only_x})
        assert u.outcome is Outcome.rejected, heard


def test_a_decoding_loop_is_no_command(nlu):
    """Whisper heard 'play the radio a bit louder' as 'play, play, play, ...' (over a hundred times): that
    is not a 'play' said twice, and the robot must not start."""
    u = nlu.understand("play, " * 120, 0.9, PLAYBACK)
    assert u.outcome is Outcome.rejected and u.command is None
    assert nlu.understand("play, play.", 0.9, PLAYBACK).command is C.play


def test_an_extra_word_is_not_taken_for_words_run_together(nlu):
    """'take a point of view on this' in babble was heard as 'take point on': not 'take point' split or run
    together (the letters differ by more than one), so it is chatter; 'takepoint' still is the command."""
    assert nlu.understand("take point on", 0.9, TEACHING).outcome is Outcome.rejected
    assert nlu.understand("takepoint", 0.9, TEACHING).command is C.take_point
    assert nlu.understand("begins pline", 0.9, TEACHING).command is C.begin


def test_the_prompt_names_a_slot_commands_unit_but_no_value(nlu):
    # a value in the prompt is what Whisper then hears: "set speed 50 percent" made "thirty" 50
    phrases = nlu.expected_phrases(PLAYBACK | {C.joint})
    assert {"set speed percent", "set acceleration percent", "set blend mm", "joint"} <= set(phrases)
    assert not any(ch.isdigit() for phrase in phrases for ch in phrase)


TELEOP = {C.help, C.home, C.stop, C.switch, C.only_x, C.axes_xy, C.lock}


@pytest.mark.parametrize("heard,allowed,whole", [
    ("Stop.", TELEOP, True),  # "stop robot" goes on from it, but is the same command
    ("switch", TELEOP, True),
    ("only x", TELEOP, False),  # "only x and y" may follow
    ("only x", TELEOP - {C.axes_xy}, True),  # unless that is not allowed now
    ("only x and y", TELEOP, True),
    ("set speed fifty", PLAYBACK, False),  # its unit may follow
    ("set speed fifty percent", PLAYBACK, True),
    ("load", PLAYBACK, False),  # a program's name may follow
    ("load pallet", PLAYBACK, False),  # ... and have more words
    ("help me", TEACHING, False),  # not a phrase said exactly
    ("take point", PLAYBACK, False),  # not allowed now
])
def test_a_whole_command_is_one_nothing_the_user_may_add_would_change(nlu, heard, allowed, whole):
    assert nlu.whole_command(heard, allowed) is whole
    # what is held open in babble: a command the user may still be saying, never what is no command yet
    command_so_far = heard not in ("help me", "take point")
    assert nlu.may_go_on(heard, allowed) is (command_so_far and not whole)


def test_an_utterance_held_open_in_babble_is_taken_only_as_its_first_clauses_said_exactly(nlu):
    """What followed the hold may be the babble's, written as clauses after the user's words: a phrase like
    a command is not enough there, the most of the first clauses that is one exactly is taken."""
    axes = TELEOP | {C.axes_xz}
    assert nlu.understand("only x, y and z, only x,", 0.9, axes).command is C.axes_xz  # like 'only x and z'
    assert nlu.understand_held("only x, y and z, only x,", 0.9, axes).command is C.only_x
    assert nlu.understand_held("Only x, and z.", 0.9, axes).command is C.axes_xz  # the pause the hold bridged
    assert nlu.understand_held("only x and y, z", 0.9, axes).command is C.axes_xy
    held = nlu.understand_held("only x why and then", 0.9, axes)
    assert held.outcome is Outcome.rejected and "no command said clearly" in held.reason and "again" in held.reason
    refused = nlu.understand_held("take point, and", 0.9, axes)  # a command not allowed now: refused as ever
    assert refused.outcome is Outcome.rejected and "not available" in refused.reason


def test_an_answer_is_whole_while_a_question_is_open(nlu):
    assert nlu.understand("delete", 0.9, TEACHING).outcome is Outcome.confirm
    assert nlu.whole_command("yes", TEACHING) and nlu.whole_command("No.", TEACHING)
    assert not nlu.whole_command("delete", TEACHING)
    assert not nlu.may_go_on("yes", TEACHING) and not nlu.may_go_on("only x", TELEOP)  # an answer is heard as said


def test_a_misheard_command_of_another_state_is_refused_by_its_name_with_the_way_to_it(nlu):
    """'end spline' heard as 'and spline' in idle (make demo): refused as 'end spline', not as no command."""
    from shared.commands import Mode
    from shared.refusals import not_available

    vocab = load_vocabulary()
    idle = {C.help, C.home, C.teaching_mode, C.teleoperation_mode, C.playback_mode, C.robot_calibration_mode}
    u = nlu.understand("and spline.", 0.9, idle, lambda c: not_available(vocab, c, Mode.idle, "idle", sorted(idle)))
    assert (u.outcome, u.command) == (Outcome.rejected, C.end)
    assert "'end spline' is not available in idle" in u.reason, u.reason
    assert nlu.understand("and spline.", 0.9, TEACHING | {C.end}).command is C.end  # where it is allowed, obeyed
    assert nlu.understand("and spline the weather", 0.9, idle).reason.endswith("is not a command: please repeat")


class Recogniser:
    """The recogniser's side of closest(): each phrase's log probability against the transcript's, `pick`
    `below` it and every other phrase `ahead` below that (nats); and the phrases it was asked about."""

    def __init__(self, pick: str | None, below: float = 1.0, ahead: float = 20.0):
        self.pick, self.below, self.ahead, self.asked = pick, below, ahead, []

    def __call__(self, phrases):
        self.asked.append(phrases)
        return [-self.below if p == self.pick else -self.below - self.ahead for p in phrases]


def test_what_is_no_command_is_asked_back_as_the_phrase_the_recogniser_scores_close_to_it(nlu):
    recogniser = Recogniser("take point")
    u = nlu.understand("Tate boy.", 0.3, TEACHING, closest=recogniser)
    assert (u.outcome, u.command, u.normalised) == (Outcome.confirm, C.take_point, "tate boy")
    assert u.reason == "did you mean 'take point'? say 'yes' or 'no'"
    assert (nlu.understand("yes", 0.9, TEACHING).outcome, nlu.pending) == (Outcome.intent, None)
    asked = recogniser.asked[0]
    assert "take point" in asked and "delete last" in asked, "every phrase of the allowed commands"
    assert "teaching mode" not in asked, "only the allowed commands"
    assert not any(p.startswith(("set speed", "load")) for p in asked), "no phrase that needs a number or name"
    assert "set speed" not in nlu.closest_candidates(PLAYBACK) and "dry run" in nlu.closest_candidates(PLAYBACK)


def test_a_close_phrase_is_asked_back_but_stop_is_obeyed_at_once(nlu):
    u = nlu.understand("Ply.", 0.9, PLAYBACK, closest=Recogniser("play"))
    assert (u.outcome, u.command) == (Outcome.confirm, C.play) and "did you mean 'play'" in u.reason
    nlu.forget_question()
    u = nlu.understand("Stahp.", 0.9, PLAYBACK, closest=Recogniser("stop"))
    assert (u.outcome, u.command) == (Outcome.intent, C.stop), "stop is never asked back"


def test_the_recogniser_is_not_asked_about_a_command_an_answer_or_what_it_finds_no_phrase_close_to(nlu):
    recogniser = Recogniser("delete")
    assert nlu.understand("Take point.", 0.9, TEACHING, closest=recogniser).command is C.take_point
    assert nlu.understand("playback mode", 0.9, TEACHING, closest=recogniser).command is C.playback_mode, \
        "a command of another state is refused by its name"
    assert nlu.understand("delete", 0.9, TEACHING).outcome is Outcome.confirm
    u = nlu.understand("Yeah, sure.", 0.9, TEACHING, closest=recogniser)
    assert u.outcome is Outcome.rejected, "a garbled answer is not turned into a command"
    assert recogniser.asked == []
    for heard, pick in (("set blend i made the digger", "help"), ("why i did that", "stop")):
        u = nlu.understand(heard, 0.9, PLAYBACK, closest=Recogniser(pick, ahead=2.0))
        assert (u.outcome, u.command) == (Outcome.rejected, None), f"'{pick}' is not what '{heard}' looks like"
    nobody = Recogniser(None)
    u = nlu.understand("the coffee machine is broken", 0.9, TEACHING, closest=nobody)
    assert (u.outcome, u.command) == (Outcome.rejected, None) and nobody.asked


@pytest.mark.parametrize("heard", ["Stop, or not.", "stop robot, save the robot.", "Okay, stop. And install that.",
                                   "Stop! You can see the end."])
def test_a_stop_heard_first_is_obeyed_whatever_the_noise_made_of_the_rest(nlu, heard):
    u = nlu.understand(heard, 0.3, TELEOP)
    assert (u.outcome, u.command) == (Outcome.intent, C.stop), heard


@pytest.mark.parametrize("heard,allowed", [
    ("can you stop by later", PLAYBACK),  # stop in another sense, not a clause of its own
    ("Stop by later, will you?", PLAYBACK),
    ("Home, then teaching mode.", TEACHING),  # only stop is taken from part of an utterance
    ("Stop, or not.", IDLE),  # nothing to stop: the usual refusal
])
def test_only_a_stop_phrase_as_the_first_clause_is_taken_from_part_of_an_utterance(nlu, heard, allowed):
    u = nlu.understand(heard, 0.9, allowed)
    assert u.outcome is Outcome.rejected and u.command is not C.stop, (heard, u)


def test_a_phrase_far_ahead_of_every_other_command_is_asked_back_though_what_was_heard_does_not_look_like_it(nlu):
    """The recogniser's scores decide how sure it is: a phrase that does not look like the transcript needs to be
    far ahead of every other command's (CLOSEST_AHEAD_CLEAR); one that looks like it, only ahead."""
    AXES = {C.help, C.home, C.stop, C.lock, C.only_x, C.only_y, C.only_z, C.all_axes}
    u = nlu.understand("And relaxes.", 0.9, AXES, closest=Recogniser("every axis", below=3.0, ahead=6.0))
    assert (u.outcome, u.command) == (Outcome.confirm, C.all_axes) and "did you mean" in u.reason
    nlu.forget_question()
    for recogniser, why in ((Recogniser("every axis", below=3.0, ahead=2.0), "not far enough ahead"),
                            (Recogniser("every axis", below=10.0, ahead=6.0), "far less likely than what was heard")):
        assert nlu.understand("And relaxes.", 0.9, AXES, closest=recogniser).command is None, why
    u = nlu.understand("Switch the light off when you leave.", 0.9, AXES | {C.switch},
                       closest=Recogniser("switch", below=0.0, ahead=9.0))
    assert u.command is None, "a phrase that leaves most of the words unexplained is not what was said"
    u = nlu.understand("But only z.", 0.9, AXES, closest=Recogniser("only z", ahead=0.5))
    assert u.command is None, "it looks like the transcript, but another command's phrase scores about as high"
    u = nlu.understand("But only z.", 0.9, AXES, closest=Recogniser("only z", below=4.0, ahead=1.5))
    assert (u.outcome, u.command) == (Outcome.confirm, C.only_z)
