; p02: three floors of four positions, two elevators (at p1 and p3), three coins, gates at f2 p2
; and f3 p4.
(define (problem elevators-p02)
  (:domain elevators)
  (:objects f2 f3 - floor p2 p3 p4 - pos e1 e2 - elevator c1 c2 c3 - coin)
  (:init (at f1 p1) (floor-above f2 f1) (floor-above f3 f2)
         (pos-left p1 p2) (pos-left p2 p3) (pos-left p3 p4)
         (shaft e1 p1) (in e1 f1) (shaft e2 p3) (in e2 f3) (gate f2 p2) (gate f3 p4)
         (coin-at c1 f2 p4) (coin-at c2 f3 p1) (coin-at c3 f1 p4))
  (:goal (and (have c1) (have c2) (have c3))))
