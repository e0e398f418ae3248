; p02: six computers, a server c1 feeding three others, two of which feed one more each; only
; the server is up.
(define (problem sysadmin-p02)
  (:domain sysadmin)
  (:objects c1 c2 c3 c4 c5 c6 - computer)
  (:init (feeds c1 c2) (feeds c1 c3) (feeds c1 c4) (feeds c2 c5) (feeds c3 c6) (up c1))
  (:goal (forall (?c - computer) (up ?c))))
