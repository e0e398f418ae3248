; a -> b -> c -> d, no spare: two moves must leave the tire intact (1/4).
(define (problem tire-chain3)
  (:domain tire)
  (:objects a b c d - location)
  (:init (vehicle-at a) (not-flattire) (road a b) (road b c) (road c d))
  (:goal (vehicle-at d)))
