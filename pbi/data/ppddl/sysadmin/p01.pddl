; p01: four computers in a ring, two of them down.
(define (problem sysadmin-p01)
  (:domain sysadmin)
  (:objects c1 c2 c3 c4 - computer)
  (:init (feeds c1 c2) (feeds c2 c3) (feeds c3 c4) (feeds c4 c1) (up c1) (up c3))
  (:goal (forall (?c - computer) (up ?c))))
