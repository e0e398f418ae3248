; The smallest triangle: from l-1-1 to l-1-3, straight through l-1-2 (no spare) or round the
; edge through l-2-1, l-3-1 and l-2-2 (a spare at each).
(define (problem triangle-tire-p01)
  (:domain triangle-tire)
  (:objects l-1-1 l-1-2 l-1-3 l-2-1 l-2-2 l-3-1 - location)
  (:init (vehicle-at l-1-1) (not-flattire)
         (road l-1-1 l-1-2) (road l-1-2 l-1-3)
         (road l-1-1 l-2-1) (road l-2-1 l-3-1) (road l-3-1 l-2-2) (road l-2-2 l-1-3)
         (road l-2-1 l-1-2) (road l-1-2 l-2-2)
         (spare-in l-2-1) (spare-in l-3-1) (spare-in l-2-2))
  (:goal (vehicle-at l-1-3)))
