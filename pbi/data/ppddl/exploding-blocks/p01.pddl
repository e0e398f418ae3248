; Three blocks: b2 sits on b1; build b1 on b3 with b3 intact.
(define (problem exploding-blocks-p01)
  (:domain exploding-blocks)
  (:objects b1 b2 b3 - block)
  (:init (emptyhand) (no-destroyed-table)
         (on-table b1) (on b2 b1) (on-table b3) (clear b2) (clear b3)
         (no-detonated b1) (no-detonated b2) (no-detonated b3)
         (no-destroyed b1) (no-destroyed b2) (no-destroyed b3))
  (:goal (and (on b1 b3) (no-destroyed b3))))
