# pbi scene file; see docs/scenarios.md
name: cut_off_pile
description: >-
  A pile near the camera whose lower object the rig's neutral view cuts off (under half of its
  silhouette in the image) and whose upper object it shows; solving it takes grab(g1),
  puton(g2).
objects:
- {id: r1, size: big, colour: red, texture_seed: 11}
- {id: g1, size: small, colour: green, texture_seed: 12}
- {id: g2, size: big, colour: green, texture_seed: 13}
piles:
- at: [0.38, 0.33]
  objects: [r1, g1]
- at: [0.58, -0.05]
  objects: [g2]
