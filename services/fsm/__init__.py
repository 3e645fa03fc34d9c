"""The main controller: a state machine whose transitions are the users' commands."""
