; a -> b -> c, no spare: the first move must leave the tire intact (1/2).
(define (problem tire-chain2)
  (:domain tire)
  (:objects a b c - location)
  (:init (vehicle-at a) (not-flattire) (road a b) (road b c))
  (:goal (vehicle-at c)))
