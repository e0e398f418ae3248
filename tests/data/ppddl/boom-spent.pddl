; b1 has detonated before: stacking it is safe.
(define (problem boom-spent)
  (:domain boom)
  (:objects b1 b2 - block)
  (:init (emptyhand) (on-table b1) (on-table b2) (clear b1) (clear b2)
         (no-destroyed b1) (no-destroyed b2))
  (:goal (and (on b1 b2) (no-destroyed b2))))
