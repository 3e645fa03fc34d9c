"""The voice service: offline speech to intents (the FSM's transitions)."""
