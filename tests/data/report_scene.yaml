# A small scene for the run report's fixture (tests/data/report_run): a small red object on a
# big green one, and a big red one alone. Clearing it up takes one grab and one puton.
name: report_scene
description: small red on big green, big red alone
objects:
  - {id: r1, size: small, colour: red, texture_seed: 103}
  - {id: r2, size: big, colour: red, texture_seed: 102}
  - {id: g1, size: big, colour: green, texture_seed: 201}
piles:
  - {at: [0.55, -0.18], objects: [g1, r1]}
  - {at: [0.52, 0.14], objects: [r2]}
