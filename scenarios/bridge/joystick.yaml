# `safeteleop bridge scenarios/bridge/joystick.yaml`: a game controller (SDL2) as the stick, with rumble while
# the assistant corrects (docs/bridges.md). Mode 2: right stick forward / left, left stick up / down.
scenario: wall.yaml
method: guarded
pilot:
  link: joystick
  axes: { forward: -righty, left: -rightx, up: -lefty }
  hold_button: a             # hold: brake to hover
  rumble: true
  stick: { dead_zone: 0.08, expo: 0.3 }
vehicle:
  link: mavlink
  listen: 127.0.0.1:14540
  remote: 127.0.0.1:14580
