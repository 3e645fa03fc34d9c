# The keyboard intent source (services/cli). Fields: services/cli/config.py
reply_timeout_s: 5
