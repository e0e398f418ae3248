; A tire world: every move may flatten the tire (1/2); a spare lying at a location can be loaded
; and then changed.
(define (domain tire)
  (:requirements :typing :strips :probabilistic-effects :negative-preconditions)
  (:types location)
  (:predicates (vehicle-at ?loc - location) (spare-in ?loc - location)
               (road ?from - location ?to - location) (not-flattire) (hasspare))
  (:action move-car
    :parameters (?from - location ?to - location)
    :precondition (and (vehicle-at ?from) (road ?from ?to) (not-flattire))
    :effect (and (vehicle-at ?to) (not (vehicle-at ?from))
                 (probabilistic 1/2 (not (not-flattire)))))
  (:action loadtire
    :parameters (?loc - location)
    :precondition (and (vehicle-at ?loc) (spare-in ?loc) (not (hasspare)))
    :effect (and (hasspare) (not (spare-in ?loc))))
  (:action changetire
    :parameters ()
    :precondition (and (hasspare) (not (not-flattire)))
    :effect (and (not (hasspare)) (not-flattire))))
