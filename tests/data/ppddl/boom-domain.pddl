; Stacking may detonate the block put down (1/10) if it has not detonated yet, destroying the
; block below.
(define (domain boom)
  (:requirements :typing :conditional-effects :probabilistic-effects :equality)
  (:types block)
  (:predicates (on ?x - block ?y - block) (on-table ?x - block) (clear ?x - block)
               (holding ?x - block) (emptyhand) (no-detonated ?x - block)
               (no-destroyed ?x - block))
  (:action pick-up-from-table
    :parameters (?x - block)
    :precondition (and (emptyhand) (clear ?x) (on-table ?x))
    :effect (and (holding ?x) (not (emptyhand)) (not (clear ?x)) (not (on-table ?x))))
  (:action put-on-block
    :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y) (not (= ?x ?y)))
    :effect (and (emptyhand) (on ?x ?y) (clear ?x) (not (holding ?x)) (not (clear ?y))
                 (probabilistic 1/10 (when (no-detonated ?x)
                                       (and (not (no-destroyed ?y)) (not (no-detonated ?x))))))))
