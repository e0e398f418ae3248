# pbi scene file; see docs/scenarios.md
name: behind_tall_pile
description: >-
  A small red cylinder (r1) behind a pile of three green ones from the camera's side of the
  table, hidden in every view of the pan-tilt unit; with the pile's top in the hand it is
  still hidden.
objects:
- {id: g1, size: big, colour: green, texture_seed: 31}
- {id: g2, size: big, colour: green, texture_seed: 32}
- {id: g3, size: big, colour: green, texture_seed: 33}
- {id: r1, size: small, colour: red, texture_seed: 34}
piles:
- at: [0.37, -0.14]
  objects: [g3, g1, g2]
- at: [0.39, -0.365]
  objects: [r1]
