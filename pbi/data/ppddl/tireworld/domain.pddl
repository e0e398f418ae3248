; The tire world of the 2004 and 2006 competitions, in its goal version: a car drives along
; two-way roads; every move gives it a flat tyre with probability 2/5, and a flat car cannot
; move. Where a spare lies it can be loaded; changing the tyre with a loaded spare works half
; the time (try again otherwise). A flat far from any spare is a dead end.
(define (domain tire)
  (:requirements :typing :negative-preconditions :probabilistic-effects)
  (:types location)
  (:predicates (vehicle-at ?l - location) (spare-in ?l - location) (road ?from ?to - location)
               (not-flattire) (hasspare))

  (:action move-car
    :parameters (?from ?to - location)
    :precondition (and (vehicle-at ?from) (road ?from ?to) (not-flattire))
    :effect (and (vehicle-at ?to) (not (vehicle-at ?from))
                 (probabilistic 2/5 (not (not-flattire)))))

  (:action loadtire
    :parameters (?l - location)
    :precondition (and (vehicle-at ?l) (spare-in ?l) (not (hasspare)))
    :effect (and (hasspare) (not (spare-in ?l))))

  (:action changetire
    :precondition (and (hasspare) (not (not-flattire)))
    :effect (probabilistic 1/2 (and (not (hasspare)) (not-flattire)))))
