; p01: two floors of three positions, one elevator at p1, two coins; a gate at f2 p2.
(define (problem elevators-p01)
  (:domain elevators)
  (:objects f2 - floor p2 p3 - pos e1 - elevator c1 c2 - coin)
  (:init (at f1 p1) (floor-above f2 f1) (pos-left p1 p2) (pos-left p2 p3)
         (shaft e1 p1) (in e1 f2) (gate f2 p2)
         (coin-at c1 f2 p3) (coin-at c2 f1 p3))
  (:goal (and (have c1) (have c2))))
