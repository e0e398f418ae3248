# Two piles of small cylinders and a small green one that the tests lay on its side in front
# of them (a campaign scene's layout after a slip, seed 0 scene 42 of `pbi bench agent --faults`).
name: small_lying
description: two piles of small cylinders; g2 is laid on its side by the tests
objects:
  - {id: g1, size: small, colour: green, texture_seed: 75632}
  - {id: g3, size: small, colour: green, texture_seed: 193292}
  - {id: g4, size: small, colour: green, texture_seed: 174087}
  - {id: g2, size: small, colour: green, texture_seed: 806960}
  - {id: r3, size: small, colour: red, texture_seed: 208639}
  - {id: r1, size: small, colour: red, texture_seed: 231388}
  - {id: r4, size: small, colour: red, texture_seed: 883314}
  - {id: r2, size: small, colour: red, texture_seed: 598114}
piles:
  - {at: [0.393, 0.043], objects: [g1, g4, g3]}
  - {at: [0.50, 0.217], objects: [r3, r1, r4, r2]}
  - {at: [0.60, -0.20], objects: [g2]}
