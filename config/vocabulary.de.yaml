# German vocabulary (NOCODE_VOCABULARY=config/vocabulary.de.yaml for the voice service, the FSM and the GUI):
# the same commands as config/vocabulary.yaml, in German; the voice service then takes Whisper base
# (multilingual, services/voice/models.py) and listens for German. Answers and refusals stay English.
# phrases: the first is the primary wording shown in help; wordings chosen far apart in sound: y is said
# "ypsilon" (Whisper took a spoken "y" for "x, y" or "z"), and "fernsteuerung" was rarely heard right.
language: de
commands:
  help:               {phrases: ["hilfe", "was kann ich sagen"], description: "Die Befehle des aktuellen Zustands"}
  home:               {phrases: ["hauptmenü", "zurück zum start"], description: "Den Modus verlassen"}
  teaching_mode:      {phrases: ["lernmodus", "einlernen"], description: "Punkte und Bahnen durch Zeigen lernen"}
  teleoperation_mode: {phrases: ["teleoperation", "fernsteuerung", "fernbedienung"], description: "Den Roboter mit der Hand bewegen"}
  playback_mode:      {phrases: ["wiedergabemodus", "wiedergabe"], description: "Ein gelerntes Programm abspielen"}
  robot_calibration_mode: {phrases: ["roboterkalibrierung", "hand auge kalibrierung"], description: "Die Roboterkamera kalibrieren (Hand-Auge)"}
  calibrate:          {phrases: ["kalibrieren", "finger kalibrieren"], description: "Lernen: den Finger kalibrieren; Roboterkalibrierung: Hand-Auge-Kalibrierung"}
  take_point:         {phrases: ["punkt nehmen", "punkt setzen", "punkt"], description: "Den Punkt unter der Fingerspitze speichern"}
  begin:              {phrases: ["bahn beginnen", "beginnen", "spline beginnen"], description: "Eine Bahn aufzeichnen"}
  end:                {phrases: ["bahn beenden", "beenden", "spline beenden"], description: "Die Bahn abschließen"}
  delete:             {phrases: ["löschen", "letzten löschen"], description: "Den letzten Punkt oder die letzte Bahn löschen"}
  lock:               {phrases: ["hand koppeln", "koppeln"], description: "Die Startlage der Hand merken und ihr folgen"}
  unlock:             {phrases: ["hand lösen", "loslassen"], description: "Der Hand nicht mehr folgen"}
  switch:             {phrases: ["umschalten", "modus wechseln"], description: "Zwischen Verschieben und Drehen wechseln"}
  only_x:             {phrases: ["nur x", "x achse"], description: "Fernsteuerung: nur die x-Achse des Roboters"}
  only_y:             {phrases: ["nur ypsilon", "ypsilon achse", "nur y"], description: "Fernsteuerung: nur die y-Achse"}
  only_z:             {phrases: ["nur z", "z achse"], description: "Fernsteuerung: nur die z-Achse"}
  axes_xy:            {phrases: ["x und ypsilon", "nur x und ypsilon", "x und y"], description: "Fernsteuerung: die x- und y-Achse"}
  axes_xz:            {phrases: ["x und z", "nur x und z"], description: "Fernsteuerung: die x- und z-Achse"}
  axes_yz:            {phrases: ["ypsilon und z", "nur ypsilon und z", "y und z"], description: "Fernsteuerung: die y- und z-Achse"}
  all_axes:           {phrases: ["alle achsen", "jede achse"], description: "Fernsteuerung: alle Achsen"}
  joint:              {phrases: ["gelenk", "gelenk bewegen"], description: "Fernsteuerung: die Hand dreht ein Gelenk (1 Basis ... 6 Handgelenk)", slot: {unit: joint, min: 1, max: 6}}
  load:               {phrases: ["programm laden", "laden"], description: "Ein gespeichertes Programm laden", takes_name: true}
  set_speed:          {phrases: ["geschwindigkeit", "tempo"], description: "Die Geschwindigkeit der Wiedergabe", slot: {unit: percent, min: 1, max: 100}}
  set_acceleration:   {phrases: ["beschleunigung"], description: "Die Beschleunigung der Wiedergabe", slot: {unit: percent, min: 1, max: 100}}
  set_blend:          {phrases: ["überschleifradius", "überschleifen"], description: "Den Überschleifradius setzen", slot: {unit: mm, min: 0, max: 50}}
  dry_run:            {phrases: ["probelauf", "vorschau"], description: "Die Bahn zeigen, ohne den Roboter zu bewegen"}
  play:               {phrases: ["abspielen", "programm starten"], description: "Das Programm auf dem Roboter abspielen"}
  stop:               {phrases: ["stopp", "anhalten", "roboter anhalten"], description: "Den Roboter sofort anhalten"}

confirm:
  "yes": ["ja", "ja bitte", "bestätigen"]
  "no": ["nein", "abbrechen", "nein danke"]
destructive: [delete]
exact_only: [teaching_mode, teleoperation_mode, playback_mode, robot_calibration_mode, calibrate, lock, switch,
             joint, load, play]

numbers: {"null": 0, eins: 1, ein: 1, eine: 1, zwei: 2, drei: 3, vier: 4, fünf: 5, sechs: 6, sieben: 7, acht: 8,
          neun: 9, zehn: 10, elf: 11, zwölf: 12, dreizehn: 13, vierzehn: 14, fünfzehn: 15, sechzehn: 16,
          siebzehn: 17, achtzehn: 18, neunzehn: 19, zwanzig: 20, fünfundzwanzig: 25, dreißig: 30, vierzig: 40,
          fünfzig: 50, sechzig: 60, siebzig: 70, fünfundsiebzig: 75, achtzig: 80, neunzig: 90, hundert: 100}
units:
  percent: ["prozent", "%"]
  mm: ["millimeter", "mm"]
fillers: ["bitte", "okay", "ok", "jetzt", "äh", "ähm", "mal", "die", "der", "das"]
prompt_heading: "Roboterbefehle"
prompt_examples: ["geschwindigkeit 50 prozent", "überschleifradius 5 millimeter", "ja", "nein"]
