# The voice service (services/voice). Fields: services/voice/config.py. Words: config/vocabulary.yaml
audio:
  kind: microphone          # microphone, or file: a .wav or a folder of them played as a stream
  device: null              # sounddevice name or index; null = the default input
  path: null
  real_time: true
vad:
  detector: silero          # silero (Silero VAD, made for speech in noise) or webrtc (webrtcvad + a noise floor)
  silero_threshold: 0.5
  aggressiveness: 2         # webrtc only
  preroll_ms: 300           # audio kept from before speech starts
  hangover_ms: 400          # silence that ends an utterance
  speculate_ms: 90          # silence after which the speech so far is recognised already (0: off)
  early_end_ms: 250         # a whole command said exactly ends here, before the hangover (0: off)
  max_utterance_s: 6        # longer speech is chatter, not a command
  # people talking behind the user (babble): with silero these apply only while most of the last ~5 s was
  # speech (babble_when_heard); with webrtc always, and they cost accuracy in loud steady noise there
  # (services/voice/config.py); null/0: off
  babble_when_heard: true
  start_above_noise_db: 6     # babble starts no utterance
  end_below_peak_db: 8        # ... nor holds one open: frames this far under the speech's peak are silence
  end_voiced_fraction: 0.2    # an utterance ends when at most this share of the last hangover was voiced
  babble_hold_ms: 600         # ... unless it is a command a longer one goes on from ("only x": "only x and z")
  push_to_talk: false       # listen only while the GUI/keyboard talk button is held
engine:
  kind: whisper             # whisper (faster-whisper) or pocketsphinx (light, grammar-based)
  model_path: null          # null = the bundled Whisper tiny.en; or any faster-whisper model folder
  compute_type: int8
  cpu_threads: 2
  beam_size: 1
  window: auto              # spliced: the encoder reads the utterance and a little silence, not all 30 s;
                            # whole; auto: spliced for tiny.en (measured), whole for others
min_confidence: 0.5         # phrase match x (0.5 + 0.5 x recogniser confidence)
