; a -> b -> c with a spare at b: a flat at b costs loadtire and changetire (certain within 4).
(define (problem tire-spare)
  (:domain tire)
  (:objects a b c - location)
  (:init (vehicle-at a) (not-flattire) (road a b) (road b c) (spare-in b))
  (:goal (vehicle-at c)))
