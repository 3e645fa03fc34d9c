"""The services of nocode-hrc: one package each, started with `python -m services.<name>`."""
