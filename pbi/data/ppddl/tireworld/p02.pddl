; p02: twelve locations on a grid of roads with spares at five of them.
(define (problem tire-p02)
  (:domain tire)
  (:objects l1 l2 l3 l4 l5 l6 l7 l8 l9 l10 l11 l12 - location)
  (:init (vehicle-at l1) (not-flattire)
         (road l1 l2) (road l2 l1) (road l2 l3) (road l3 l2) (road l3 l4) (road l4 l3) (road l5 l6) (road l6 l5) (road l6 l7) (road l7 l6) (road l7 l8) (road l8 l7) (road l9 l10) (road l10 l9) (road l10 l11) (road l11 l10) (road l11 l12) (road l12 l11) (road l1 l5) (road l5 l1) (road l5 l9) (road l9 l5) (road l2 l6) (road l6 l2) (road l6 l10) (road l10 l6) (road l3 l7) (road l7 l3) (road l7 l11) (road l11 l7) (road l4 l8) (road l8 l4) (road l8 l12) (road l12 l8)
         (spare-in l2) (spare-in l6) (spare-in l9) (spare-in l11) (spare-in l8))
  (:goal (vehicle-at l12)))
