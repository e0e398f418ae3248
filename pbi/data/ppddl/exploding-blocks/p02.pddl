; Four blocks: a tower b3 on b2 on b1 and b4 alone; build b1 on b2 on b4 with b4 intact.
(define (problem exploding-blocks-p02)
  (:domain exploding-blocks)
  (:objects b1 b2 b3 b4 - block)
  (:init (emptyhand) (no-destroyed-table)
         (on-table b1) (on b2 b1) (on b3 b2) (on-table b4) (clear b3) (clear b4)
         (no-detonated b1) (no-detonated b2) (no-detonated b3) (no-detonated b4)
         (no-destroyed b1) (no-destroyed b2) (no-destroyed b3) (no-destroyed b4))
  (:goal (and (on b1 b2) (on b2 b4) (no-destroyed b4))))
