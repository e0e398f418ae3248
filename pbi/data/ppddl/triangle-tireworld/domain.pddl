; A triangle tire world for pbi, written from the documented semantics of the domain of the
; 2008 probabilistic planning competition: a car drives along one-way roads; every move may
; leave it with a flat tire (probability 1/2), and a flat car can only go on after loading a
; spare tire where one lies and changing the tire. The short roads have no spares; the long way
; round the edge of the triangle has a spare at every stop.
(define (domain triangle-tire)
  (:requirements :typing :strips :probabilistic-effects :negative-preconditions)
  (:types location)
  (:predicates (vehicle-at ?loc - location) (spare-in ?loc - location)
               (road ?from - location ?to - location) (not-flattire) (hasspare))

  (:action move-car
    :parameters (?from - location ?to - location)
    :precondition (and (vehicle-at ?from) (road ?from ?to) (not-flattire))
    :effect (and (vehicle-at ?to) (not (vehicle-at ?from))
                 (probabilistic 0.5 (not (not-flattire)))))

  (:action loadtire
    :parameters (?loc - location)
    :precondition (and (vehicle-at ?loc) (spare-in ?loc) (not (hasspare)))
    :effect (and (hasspare) (not (spare-in ?loc))))

  (:action changetire
    :parameters ()
    :precondition (and (hasspare) (not (not-flattire)))
    :effect (and (not (hasspare)) (not-flattire))))
