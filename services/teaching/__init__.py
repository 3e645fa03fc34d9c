"""The teaching mode: points and splines from the fingertip stream, on the FSM's forwarded commands,
saved as a versioned program."""
