; p01: three zones; the helicopter is on the ground at its base.
(define (problem rescue-p01)
  (:domain rescue)
  (:objects z1 z2 z3 - zone)
  (:init (at base) (landed) (alive))
  (:goal (finished))
  (:goal-reward 100)
  (:metric maximize (reward)))
