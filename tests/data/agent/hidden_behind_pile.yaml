# pbi scene file; see docs/scenarios.md
name: hidden_behind_pile
description: >-
  A small object (d) behind a three-object pile, hidden by it in one eye from every view of
  the pan-tilt unit.
objects:
- {id: a, size: big, colour: red, texture_seed: 21}
- {id: b, size: big, colour: green, texture_seed: 22}
- {id: c, size: big, colour: red, texture_seed: 23}
- {id: d, size: small, colour: green, texture_seed: 24}
piles:
- at: [0.52, 0.14]
  objects: [a, b, c]
- at: [0.60, -0.02]
  objects: [d]
