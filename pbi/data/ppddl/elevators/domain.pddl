; Elevators in the style of the 2006 competition's: a person collects coins on the floors of a
; building. Elevators run in shafts at fixed positions; the person steps in and out where an
; elevator is. Walking one position left or right along a floor works 7 times in 10; a failed
; step at a gate sends the person back to the entrance (position p1 of floor f1).
(define (domain elevators)
  (:requirements :typing :equality :negative-preconditions :conditional-effects
                 :probabilistic-effects)
  (:types elevator floor pos coin)
  (:constants f1 - floor p1 - pos)
  (:predicates (floor-above ?upper ?lower - floor) (pos-left ?left ?right - pos)
               (in ?e - elevator ?f - floor) (at ?f - floor ?p - pos)
               (shaft ?e - elevator ?p - pos) (inside ?e - elevator) (gate ?f - floor ?p - pos)
               (coin-at ?c - coin ?f - floor ?p - pos) (have ?c - coin))

  (:action go-up
    :parameters (?e - elevator ?f ?up - floor)
    :precondition (and (in ?e ?f) (floor-above ?up ?f))
    :effect (and (in ?e ?up) (not (in ?e ?f))))

  (:action go-down
    :parameters (?e - elevator ?f ?down - floor)
    :precondition (and (in ?e ?f) (floor-above ?f ?down))
    :effect (and (in ?e ?down) (not (in ?e ?f))))

  (:action step-in
    :parameters (?e - elevator ?f - floor ?p - pos)
    :precondition (and (at ?f ?p) (in ?e ?f) (shaft ?e ?p))
    :effect (and (inside ?e) (not (at ?f ?p))))

  (:action step-out
    :parameters (?e - elevator ?f - floor ?p - pos)
    :precondition (and (inside ?e) (in ?e ?f) (shaft ?e ?p))
    :effect (and (at ?f ?p) (not (inside ?e))))

  (:action walk
    :parameters (?f - floor ?p ?to - pos)
    :precondition (and (at ?f ?p) (or (pos-left ?p ?to) (pos-left ?to ?p)))
    :effect (probabilistic
              7/10 (and (not (at ?f ?p)) (at ?f ?to))
              3/10 (when (and (gate ?f ?p) (not (and (= ?f f1) (= ?p p1))))
                     (and (not (at ?f ?p)) (at f1 p1)))))

  (:action collect
    :parameters (?c - coin ?f - floor ?p - pos)
    :precondition (and (coin-at ?c ?f ?p) (at ?f ?p))
    :effect (and (have ?c) (not (coin-at ?c ?f ?p)))))
