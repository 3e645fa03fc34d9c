"""The short tutorial shown the first time a mode is entered in a browser tab: (icon, title, text) steps."""

from __future__ import annotations

from shared.commands import Mode

STEPS: dict[Mode, list[tuple[str, str, str]]] = {
    Mode.teaching: [
        ("back_hand", "Calibrate your finger", "Hold the tip of your index finger on the middle of the marker's "
         "near edge and say “calibrate” (or press it). Hold still until the page says calibrated."),
        ("ads_click", "Take points", "Point at a spot on the workpiece, hold still and say “take point”. The point "
         "appears in the 3D view and the count goes up."),
        ("gesture", "Trace a path", "Put your finger at the start, say “begin”, trace the path at an even pace, "
         "hold still at the end and say “end”. Losing the hand from view interrupts the path."),
        ("undo", "Correct and finish", "“delete” removes the last point or path (it asks you to confirm). "
         "“home” saves the program and leaves teaching."),
    ],
    Mode.teleoperation: [
        ("pan_tool", "Lock your hand", "Show your open hand to the teleoperation camera and say “lock”: where "
         "it is now is the zero. The box on the picture is the dead zone."),
        ("open_with", "Move the robot", "Move the hand out of the box: the robot follows the offset. “switch” "
         "toggles translation and rotation; “only x”, “axes x y”, “all axes” choose the axes."),
        ("front_hand", "Stop", "Pull the hand out of view, or say “unlock” or “stop”: the robot stops."),
    ],
    Mode.playback: [
        ("folder_open", "Load a program", "Say “load program …” or pick it and press load."),
        ("speed", "Set speed, acceleration, blend", "“set speed 50 percent”, “set acceleration 30 percent”, "
         "“set blend 5 mm”; “dry run” shows the path without moving the robot."),
        ("play_arrow", "Play", "Clear the cell and say “play”. “stop” (or the red E-STOP) halts the robot."),
    ],
    Mode.robot_calibration: [
        ("camera", "Hand-eye calibration", "Place the calibration board on the table in view of the robot "
         "camera and say “calibrate”: the robot moves through the views by itself."),
        ("check_circle", "Result", "The five OpenCV methods are compared; the best one is saved and used for "
         "playback."),
    ],
}
