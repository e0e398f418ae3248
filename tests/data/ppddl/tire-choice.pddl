; a -> m -> g is short, with no spare at m; a -> x -> y -> g is long, with spares at x and y.
; The short way arrives with probability 1/2 (a flat at m is a dead end), the long one surely.
(define (problem tire-choice)
  (:domain tire)
  (:objects a m x y g - location)
  (:init (vehicle-at a) (not-flattire) (road a m) (road m g) (road a x) (road x y) (road y g)
         (spare-in x) (spare-in y))
  (:goal (vehicle-at g)))
