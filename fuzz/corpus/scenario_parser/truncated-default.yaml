# The README's first command: a short, visually clear flight. A corridor (two 4.3 m walls) ends in a
# wall; the operator model flies straight down the corridor at 1 m/s and into the end wall. The
# assistant (default method) lets it fly untouched along the corridor and stops it before the wall.
# T