; A domain and its problem in one file.
(define (domain coin)
  (:requirements :probabilistic-effects)
  (:predicates (heads) (tossed))
  (:action toss :precondition (not (tossed))
    :effect (and (tossed) (probabilistic 3/10 (heads)))))

(define (problem coin-p)
  (:domain coin)
  (:init)
  (:goal (heads)))
