; A small domain that uses every construct of the competitions' PPDDL, for the tests:
; types with a hierarchy and 'either', constants, or/exists/forall/imply in preconditions,
; goals and 'when' conditions, forall effects, nested probabilistic effects and rewards.
(define (domain adl)
  (:requirements :adl :typing :equality :negative-preconditions :disjunctive-preconditions
                 :existential-preconditions :universal-preconditions
                 :quantified-preconditions :conditional-effects :probabilistic-effects
                 :rewards)
  (:types tool - object hammer saw - tool room)
  (:constants shed - room)
  (:predicates (in ?t - tool ?r - room) (lit ?r - room) (done) (broken ?t - tool)
               (painted ?r - room))
  (:functions (reward))

  ; needs some tool in the shed, or the shed lit
  (:action work
    :parameters (?r - room)
    :precondition (or (exists (?t - tool) (in ?t shed)) (lit shed))
    :effect (and (painted ?r) (decrease (reward) 1)))

  ; every tool back into the shed: a forall effect under a when
  (:action tidy
    :precondition (imply (lit shed) (not (done)))
    :effect (forall (?t - tool) (when (not (broken ?t)) (in ?t shed))))

  ; nested probabilistic: 1/2 of 1/2 of the time it is done
  (:action try
    :parameters (?t - (either hammer saw))
    :precondition (forall (?r - room) (painted ?r))
    :effect (probabilistic 1/2 (probabilistic 1/2 (and (done) (increase (reward) 10))
                                              1/2 (broken ?t))))

  (:action light
    :effect (lit shed)))
