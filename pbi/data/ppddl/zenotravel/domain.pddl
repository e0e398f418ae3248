; Zeno travel in the style of the 2006 and 2008 competitions': aircraft carry people between
; cities, burning one fuel level per flight (a fast zoom burns two). Every step takes effect
; only with some probability per attempt — boarding 1/2, debarking 1/4, a flight 1/25, a zoom
; 1/15, refuelling 1/7 — so each is started and then completed, perhaps after many tries. An
; aircraft may only take off when nobody is boarding or leaving any aircraft, and every flight
; or zoom attempt costs (a negative reward).
(define (domain zeno)
  (:requirements :typing :universal-preconditions :negative-preconditions
                 :probabilistic-effects :rewards)
  (:types aircraft person city level)
  (:predicates (person-at ?p - person ?c - city) (aircraft-at ?a - aircraft ?c - city)
               (boarding ?p - person ?a - aircraft) (debarking ?p - person ?a - aircraft)
               (aboard ?p - person ?a - aircraft) (busy ?p - person)
               (fuel ?a - aircraft ?l - level) (one-less ?l ?lower - level)
               (in-flight ?a - aircraft ?to - city) (zooming ?a - aircraft ?to - city)
               (refuelling ?a - aircraft))

  (:action start-boarding
    :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (person-at ?p ?c) (aircraft-at ?a ?c) (not (busy ?p)))
    :effect (and (not (person-at ?p ?c)) (busy ?p) (boarding ?p ?a)))

  (:action finish-boarding
    :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (boarding ?p ?a) (aircraft-at ?a ?c))
    :effect (probabilistic 1/2 (and (not (boarding ?p ?a)) (not (busy ?p)) (aboard ?p ?a))))

  (:action start-debarking
    :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (aboard ?p ?a) (aircraft-at ?a ?c) (not (busy ?p)))
    :effect (and (not (aboard ?p ?a)) (busy ?p) (debarking ?p ?a)))

  (:action finish-debarking
    :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (debarking ?p ?a) (aircraft-at ?a ?c))
    :effect (probabilistic 1/4 (and (not (debarking ?p ?a)) (not (busy ?p))
                                    (person-at ?p ?c))))

  (:action take-off
    :parameters (?a - aircraft ?from ?to - city ?l ?lower - level)
    :precondition (and (aircraft-at ?a ?from) (not (= ?from ?to)) (fuel ?a ?l)
                       (one-less ?l ?lower) (not (refuelling ?a))
                       (forall (?p - person) (not (busy ?p))))
    :effect (and (not (aircraft-at ?a ?from)) (in-flight ?a ?to)))

  (:action land
    :parameters (?a - aircraft ?to - city ?l ?lower - level)
    :precondition (and (in-flight ?a ?to) (fuel ?a ?l) (one-less ?l ?lower))
    :effect (and (decrease (reward) 10)
                 (probabilistic 1/25 (and (not (in-flight ?a ?to)) (aircraft-at ?a ?to)
                                          (not (fuel ?a ?l)) (fuel ?a ?lower)))))

  (:action zoom-off
    :parameters (?a - aircraft ?from ?to - city ?l ?lower ?lowest - level)
    :precondition (and (aircraft-at ?a ?from) (not (= ?from ?to)) (fuel ?a ?l)
                       (one-less ?l ?lower) (one-less ?lower ?lowest) (not (refuelling ?a))
                       (forall (?p - person) (not (busy ?p))))
    :effect (and (not (aircraft-at ?a ?from)) (zooming ?a ?to)))

  (:action zoom-land
    :parameters (?a - aircraft ?to - city ?l ?lower ?lowest - level)
    :precondition (and (zooming ?a ?to) (fuel ?a ?l) (one-less ?l ?lower)
                       (one-less ?lower ?lowest))
    :effect (and (decrease (reward) 25)
                 (probabilistic 1/15 (and (not (zooming ?a ?to)) (aircraft-at ?a ?to)
                                          (not (fuel ?a ?l)) (fuel ?a ?lowest)))))

  (:action start-refuelling
    :parameters (?a - aircraft ?c - city ?l ?higher - level)
    :precondition (and (aircraft-at ?a ?c) (fuel ?a ?l) (one-less ?higher ?l)
                       (not (refuelling ?a)))
    :effect (refuelling ?a))

  (:action finish-refuelling
    :parameters (?a - aircraft ?l ?higher - level)
    :precondition (and (refuelling ?a) (fuel ?a ?l) (one-less ?higher ?l))
    :effect (probabilistic 1/7 (and (not (refuelling ?a)) (not (fuel ?a ?l))
                                    (fuel ?a ?higher)))))
