; A box world in the style of the 2008 competition's: trucks drive boxes between cities by road
; and planes fly them between airports. Loading and unloading have no precondition; they do
; something only when the box and the vehicle are in the same city. A truck reaches the city it
; drives to with probability 4/5; otherwise it ends up, with equal chances, in one of the
; two cities a wrong turn from its start leads to. Flying is reliable. The goal: every box in its
; destination city.
(define (domain box-delivery)
  (:requirements :typing :equality :negative-preconditions :conditional-effects
                 :probabilistic-effects :existential-preconditions :universal-preconditions
                 :rewards)
  (:types city vehicle - object truck plane - vehicle box)
  (:predicates (box-in ?b - box ?c - city) (vehicle-in ?v - vehicle ?c - city)
               (box-on ?b - box ?v - vehicle) (destination ?b - box ?c - city)
               (road ?from ?to - city) (detour1 ?from ?to - city)
               (detour2 ?from ?to - city) (airport ?c - city))

  (:action load
    :parameters (?b - box ?v - vehicle ?c - city)
    :effect (when (and (box-in ?b ?c) (vehicle-in ?v ?c) (not (destination ?b ?c)))
              (and (box-on ?b ?v) (not (box-in ?b ?c)))))

  (:action unload
    :parameters (?b - box ?v - vehicle ?c - city)
    :effect (when (and (box-on ?b ?v) (vehicle-in ?v ?c))
              (and (box-in ?b ?c) (not (box-on ?b ?v)))))

  (:action drive
    :parameters (?t - truck ?from ?to - city)
    :precondition (and (vehicle-in ?t ?from) (road ?from ?to))
    :effect (and (not (vehicle-in ?t ?from))
                 (probabilistic
                   4/5 (vehicle-in ?t ?to)
                   1/5 (forall (?d1 - city)
                         (when (detour1 ?from ?d1)
                           (forall (?d2 - city)
                             (when (detour2 ?from ?d2)
                               (probabilistic 1/2 (vehicle-in ?t ?d1)
                                              1/2 (vehicle-in ?t ?d2)))))))))

  (:action fly
    :parameters (?p - plane ?from ?to - city)
    :precondition (and (vehicle-in ?p ?from) (airport ?from) (airport ?to)
                       (not (= ?from ?to)))
    :effect (and (not (vehicle-in ?p ?from)) (vehicle-in ?p ?to))))

; p02: five cities, a ring road c1-c2-c3-c4-c5 and a road c1-c3; airports in c1 and c4; two
; trucks, one plane, three boxes.
(define (problem box-delivery-p02)
  (:domain box-delivery)
  (:objects c1 c2 c3 c4 c5 - city t1 t2 - truck p1 - plane b1 b2 b3 - box)
  (:init (road c1 c2) (road c2 c1) (road c2 c3) (road c3 c2) (road c3 c4) (road c4 c3)
         (road c4 c5) (road c5 c4) (road c5 c1) (road c1 c5) (road c1 c3) (road c3 c1)
         (detour1 c1 c2) (detour2 c1 c5) (detour1 c2 c1) (detour2 c2 c3)
         (detour1 c3 c2) (detour2 c3 c4) (detour1 c4 c3) (detour2 c4 c5)
         (detour1 c5 c4) (detour2 c5 c1)
         (airport c1) (airport c4)
         (vehicle-in t1 c2) (vehicle-in t2 c5) (vehicle-in p1 c4)
         (box-in b1 c3) (destination b1 c5) (box-in b2 c2) (destination b2 c4)
         (box-in b3 c5) (destination b3 c1))
  (:goal (forall (?b - box) (exists (?c - city) (and (destination ?b ?c) (box-in ?b ?c)))))
  (:goal-reward 1)
  (:metric maximize (reward)))
