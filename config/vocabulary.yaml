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
  playback_mode:      {phrases: ["playback mode", "replay mode"], description: "Play a taught program on the robot"}
  robot_calibration_mode: {phrases: ["robot calibration", "hand eye calibration"], description: "Calibrate the robot camera (hand-eye) and find the target"}
  calibrate:          {phrases: ["calibrate", "calibrate finger"], description: "Teaching: calibrate your fingertip offset; robot calibration: run the hand-eye calibration"}
  take_point:         {phrases: ["take point", "get point", "take", "get"], description: "Register the point under your fingertip"}
  begin:              {phrases: ["begin spline", "begin", "start spline"], description: "Start recording a path"}
  end:                {phrases: ["end spline", "end", "finish spline"], description: "Finish recording the path"}
  delete:             {phrases: ["delete", "delete last", "remove last"], description: "Delete the last point or path"}
  lock:               {phrases: ["lock hand", "lock on"], description: "Register the hand's start position and follow it"}
  unlock:             {phrases: ["release hand", "release", "unlock"], description: "Stop following the hand"}
  switch:             {phrases: ["switch", "switch mode"], description: "Toggle between translation and rotation (from joint mode: translation)"}
  only_x:             {phrases: ["only x", "x only", "x axis"], description: "Teleoperation: move along (or turn about) the robot's x axis only"}
  only_y:             {phrases: ["only y", "y only", "y axis"], description: "Teleoperation: the robot's y axis only"}
  only_z:             {phrases: ["only z", "z only", "z axis"], description: "Teleoperation: the robot's z axis only"}
  axes_xy:            {phrases: ["x and y", "only x and y"], description: "Teleoperation: the robot's x and y axes"}
  axes_xz:            {phrases: ["x and z", "only x and z"], description: "Teleoperation: the robot's x and z axes"}
  axes_yz:            {phrases: ["y and z", "only y and z"], description: "Teleoperation: the robot's y and z axes"}
  all_axes:           {phrases: ["all axes", "every axis"], description: "Teleoperation: every axis"}
  joint:              {phrases: ["joint", "move joint"], description: "Teleoperation: the hand turns one joint (1 base ... 6 wrist)", slot: {unit: joint, min: 1, max: 6}}
  load:               {phrases: ["load program", "load"], description: "Load a saved program", takes_name: true}
  set_speed:          {phrases: ["set speed", "speed"], description: "Set the playback speed", slot: {unit: percent, min: 1, max: 100}}
  set_acceleration:   {phrases: ["set acceleration", "acceleration"], description: "Set the playback acceleration", slot: {unit: percent, min: 1, max: 100}}
  set_blend:          {phrases: ["set blend", "blend radius", "blend"], description: "Set the blend radius", slot: {unit: mm, min: 0, max: 50}}
  dry_run:            {phrases: ["dry run", "preview"], description: "Show the path without moving the robot"}
  play:               {phrases: ["play", "start playback", "run program"], description: "Play the program on the robot"}
  stop:               {phrases: ["stop", "stop robot"], description: "Stop the robot now"}

# Spoken confirmation of destructive commands ("delete" asks "are you sure?").
confirm:
  "yes": ["yes", "yes please", "confirm", "do it"]
  "no": ["no", "cancel", "no thanks", "keep it"]
destructive: [delete]
# Commands that move the robot or change the mode: obeyed only when heard exactly as a phrase here; a phrase
# heard nearly is asked back ("did you mean ...? yes / no"). Wordings are chosen far apart in sound: "halt"
# was heard as "help" and "unlock" as "lock", so neither "halt" nor a bare "lock" is a phrase.
exact_only: [teaching_mode, teleoperation_mode, playback_mode, robot_calibration_mode, calibrate, lock, switch,
             joint, load, play]

# Number words of this language and unit words, for slots ("set speed fifty percent").
numbers: {zero: 0, one: 1, two: 2, three: 3, four: 4, five: 5, six: 6, seven: 7, eight: 8, nine: 9, ten: 10,
          eleven: 11, twelve: 12, thirteen: 13, fourteen: 14, fifteen: 15, sixteen: 16, seventeen: 17,
          eighteen: 18, nineteen: 19, twenty: 20, thirty: 30, forty: 40, fifty: 50, sixty: 60, seventy: 70,
          eighty: 80, ninety: 90, hundred: 100}
units:
  percent: ["percent", "per cent", "%"]
  mm: ["mm", "millimeter", "millimeters", "millimetre", "millimetres"]
# Words around a command that change nothing ("okay, take point please").
fillers: ["please", "okay", "ok", "now", "the", "uh", "um"]
# The recogniser is prompted with "<prompt_heading>: <phrases>, <prompt_examples>."
prompt_heading: "Robot commands"
prompt_examples: ["set speed 50 percent", "blend 5 millimeters", "yes", "no"]
