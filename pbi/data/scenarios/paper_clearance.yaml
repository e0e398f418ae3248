# The test scene of Toussaint et al. (ICRA 2010): two big and one small red object and two big
# green objects in three piles; two piles hold two objects of different colours. Clearing it up
# (every colour in one single-coloured pile, nothing in hand) takes three grab-and-place actions.
name: paper_clearance
description: two big + one small red, two big green; three piles, two of them mixed
objects:
  - {id: r1, size: big, colour: red, texture_seed: 101}
  - {id: r2, size: big, colour: red, texture_seed: 102}
  - {id: r3, size: small, colour: red, texture_seed: 103}
  - {id: g1, size: big, colour: green, texture_seed: 201}
  - {id: g2, size: big, colour: green, texture_seed: 202}
piles:                       # bottom to top; at: [x, y] on the table in metres
  - {at: [0.55, -0.24], objects: [g1, r1]}
  - {at: [0.50, 0.02], objects: [r2]}
  - {at: [0.55, 0.26], objects: [g2, r3]}
