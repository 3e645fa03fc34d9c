# The main controller (services/fsm). Fields: services/fsm/config.py
min_confidence: 0.5    # intents heard with less confidence are refused with "please repeat"
