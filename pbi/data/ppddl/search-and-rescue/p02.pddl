; p02: five zones.
(define (problem rescue-p02)
  (:domain rescue)
  (:objects z1 z2 z3 z4 z5 - zone)
  (:init (at base) (landed) (alive))
  (:goal (finished))
  (:goal-reward 100)
  (:metric maximize (reward)))
