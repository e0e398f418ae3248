; Search and rescue in the style of the 2008 competition's: a helicopter leaves its base to find
; a person in one of the zones. Exploring a zone from the air tells whether the helicopter can
; land there (7 times in 10). Landing where the person is picks them up 4 times in 5; 1 time in
; 5 the person does not survive. Every flight with the person aboard risks their life (1 in
; 20). The mission ends at the base, with the person rescued or lost; a rescue earns 1000, a
; loss costs 1000.
(define (domain rescue)
  (:requirements :typing :equality :negative-preconditions :disjunctive-preconditions
                 :universal-preconditions :conditional-effects :probabilistic-effects
                 :rewards)
  (:types zone)
  (:constants base - zone)
  (:predicates (at ?z - zone) (explored ?z - zone) (landable ?z - zone) (aboard)
               (alive) (rescued) (landed) (finished))

  (:action fly
    :parameters (?to - zone)
    :precondition (and (not (landed)) (not (at ?to)) (imply (not (= ?to base)) (alive)))
    :effect (and (at ?to)
                 (forall (?from - zone) (when (at ?from) (not (at ?from))))
                 (when (and (aboard) (alive))
                   (probabilistic 1/20 (and (not (alive)) (decrease (reward) 1000))))))

  (:action explore
    :parameters (?z - zone)
    :precondition (and (at ?z) (not (= ?z base)) (not (landed)) (alive) (not (explored ?z)))
    :effect (and (explored ?z) (probabilistic 7/10 (landable ?z))))

  (:action land
    :parameters (?z - zone)
    :precondition (and (at ?z) (not (landed))
                       (or (= ?z base) (and (alive) (landable ?z))))
    :effect (and (landed)
                 (when (and (alive) (aboard) (= ?z base))
                   (and (rescued) (increase (reward) 1000)))
                 (when (and (alive) (not (aboard)) (not (= ?z base)))
                   (probabilistic 4/5 (aboard)
                                  1/5 (and (not (alive)) (decrease (reward) 1000))))))

  (:action take-off
    :parameters (?z - zone)
    :precondition (and (landed) (at ?z) (imply (= ?z base) (and (alive) (not (rescued)))))
    :effect (not (landed)))

  (:action end-mission
    :precondition (and (at base) (or (rescued) (not (alive))))
    :effect (finished)))
