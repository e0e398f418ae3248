; p01: seven locations; the direct way l1-l2-l7 has no spare, the way round l1-l3-l4-l5-l7
; has spares at l3 and l5.
(define (problem tire-p01)
  (:domain tire)
  (:objects l1 l2 l3 l4 l5 l6 l7 - location)
  (:init (vehicle-at l1) (not-flattire)
         (road l1 l2) (road l2 l1) (road l2 l7) (road l7 l2) (road l1 l3) (road l3 l1) (road l3 l4) (road l4 l3) (road l4 l5) (road l5 l4) (road l5 l7) (road l7 l5) (road l4 l6) (road l6 l4)
         (spare-in l3) (spare-in l5) (spare-in l6))
  (:goal (vehicle-at l7)))
