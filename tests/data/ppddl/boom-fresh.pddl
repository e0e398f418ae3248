; b1 has not detonated: stacking it on b2 destroys b2 with probability 1/10.
(define (problem boom-fresh)
  (:domain boom)
  (:objects b1 b2 - block)
  (:init (emptyhand) (on-table b1) (on-table b2) (clear b1) (clear b2)
         (no-detonated b1) (no-destroyed b1) (no-destroyed b2))
  (:goal (and (on b1 b2) (no-destroyed b2))))
