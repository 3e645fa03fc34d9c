# The spoken/typed vocabulary: one entry per command (names from shared/commands.py).
# phrases: what a user may say; the first is the primary wording shown in help.
# slot: a number that follows the phrase ("speed 50"), with its unit and allowed range.
# Another language or plant-specific words: copy this file and point NOCODE_VOCABULARY at it.
language: en
commands:
  help:               {phrases: ["help", "what can i say"], description: "List the commands of the current state"}
  home:               {phrases: ["home", "go home", "main menu"], description: "Leave the mode and return to idle"}
  teaching_mode:      {phrases: ["teaching mode", "teach mode", "start teaching"], description: "Teach points and paths by pointing"}
  teleoperation_mode: {phrases: ["teleoperation mode", "teleoperation", "remote control"], description: "Move the robot with your hand"}
  playback_mode:      {phrases: ["playback mode", "playback", "replay mode"], description: "Play a taught program on the robot"}
  calibrate:          {phrases: ["calibrate", "calibrate finger"], description: "Calibrate your fingertip offset on the marker"}
  take_point:         {phrases: ["take point", "get point", "take", "get"], description: "Register the point under your fingertip"}
  begin:              {phrases: ["begin", "begin spline", "start spline"], description: "Start recording a path"}
  end:                {phrases: ["end", "end spline", "finish spline"], description: "Finish recording the path"}
  delete:             {phrases: ["delete", "delete last", "remove last"], description: "Delete the last point or path"}
  lock:               {phrases: ["lock", "lock hand"], description: "Register the hand's start position and follow it"}
  unlock:             {phrases: ["unlock", "release"], description: "Stop following the hand"}
  switch:             {phrases: ["switch", "switch mode"], description: "Toggle between translation and rotation"}
  load:               {phrases: ["load program", "load"], description: "Load a saved program", takes_name: true}
  set_speed:          {phrases: ["set speed", "speed"], description: "Set the playback speed", slot: {unit: percent, min: 1, max: 100}}
  set_acceleration:   {phrases: ["set acceleration", "acceleration"], description: "Set the playback acceleration", slot: {unit: percent, min: 1, max: 100}}
  set_blend:          {phrases: ["set blend", "blend radius", "blend"], description: "Set the blend radius", slot: {unit: mm, min: 0, max: 50}}
  dry_run:            {phrases: ["dry run", "preview"], description: "Show the path without moving the robot"}
  play:               {phrases: ["play", "start playback", "run program"], description: "Play the program on the robot"}
  stop:               {phrases: ["stop", "halt"], description: "Stop the robot now"}
