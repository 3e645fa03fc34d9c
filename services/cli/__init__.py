"""The keyboard intent source: the redundant input when it is too noisy to speak."""
