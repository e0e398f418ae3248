; A rectangle tire world in the style of the 2008 competition's: a car crosses a grid from the
; lower left to the upper right corner. A straight move along a safe column (up, down) or a
; safe row (left, right) always works; elsewhere it works with probability 4/5 (the car stays
; put otherwise). Diagonal moves are quicker but work only 4 times in 5 anywhere. Some cells
; are unsafe: whatever move the car makes out of one is fatal.
(define (domain rectangle-tire)
  (:requirements :typing :negative-preconditions :conditional-effects
                 :probabilistic-effects :disjunctive-preconditions)
  (:types coord)
  (:predicates (xpos ?x - coord) (ypos ?y - coord) (next ?a ?b - coord)
               (safe-column ?x - coord) (safe-row ?y - coord) (unsafe ?x ?y - coord)
               (dead))

  (:action up
    :parameters (?x ?y ?y2 - coord)
    :precondition (and (not (dead)) (xpos ?x) (ypos ?y) (next ?y ?y2))
    :effect (and (when (unsafe ?x ?y) (dead))
                 (probabilistic 4/5 (and (not (ypos ?y)) (ypos ?y2))
                                1/5 (when (safe-column ?x) (and (not (ypos ?y)) (ypos ?y2))))))

  (:action down
    :parameters (?x ?y ?y2 - coord)
    :precondition (and (not (dead)) (xpos ?x) (ypos ?y) (next ?y2 ?y))
    :effect (and (when (unsafe ?x ?y) (dead))
                 (probabilistic 4/5 (and (not (ypos ?y)) (ypos ?y2))
                                1/5 (when (safe-column ?x) (and (not (ypos ?y)) (ypos ?y2))))))

  (:action right
    :parameters (?x ?y ?x2 - coord)
    :precondition (and (not (dead)) (xpos ?x) (ypos ?y) (next ?x ?x2))
    :effect (and (when (unsafe ?x ?y) (dead))
                 (probabilistic 4/5 (and (not (xpos ?x)) (xpos ?x2))
                                1/5 (when (safe-row ?y) (and (not (xpos ?x)) (xpos ?x2))))))

  (:action left
    :parameters (?x ?y ?x2 - coord)
    :precondition (and (not (dead)) (xpos ?x) (ypos ?y) (next ?x2 ?x))
    :effect (and (when (unsafe ?x ?y) (dead))
                 (probabilistic 4/5 (and (not (xpos ?x)) (xpos ?x2))
                                1/5 (when (safe-row ?y) (and (not (xpos ?x)) (xpos ?x2))))))

  (:action diagonal
    :parameters (?x ?y ?x2 ?y2 - coord)
    :precondition (and (not (dead)) (xpos ?x) (ypos ?y)
                       (or (and (next ?x ?x2) (next ?y ?y2)) (and (next ?x ?x2) (next ?y2 ?y))
                           (and (next ?x2 ?x) (next ?y ?y2)) (and (next ?x2 ?x) (next ?y2 ?y))))
    :effect (and (when (unsafe ?x ?y) (dead))
                 (probabilistic 4/5 (and (not (xpos ?x)) (xpos ?x2) (not (ypos ?y))
                                         (ypos ?y2))))))
