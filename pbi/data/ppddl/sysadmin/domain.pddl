; A system administrator in the style of the 2008 competition's SysAdmin (after Guestrin,
; Koller and Parr 2001): computers on a network are up or down. Rebooting one brings it up;
; meanwhile every other computer that depends on one that is down goes down too with
; probability 1/5, and any other computer fails by itself with probability 1/20. The goal:
; every computer up at once.
(define (domain sysadmin)
  (:requirements :typing :negative-preconditions :existential-preconditions
                 :universal-preconditions :conditional-effects :probabilistic-effects :equality)
  (:types computer)
  (:predicates (up ?c - computer) (feeds ?from ?to - computer))

  (:action reboot
    :parameters (?c - computer)
    :precondition (not (up ?c))
    :effect (and (up ?c)
                 (forall (?d - computer)
                   (when (and (up ?d) (not (= ?d ?c)))
                     (and (when (exists (?e - computer) (and (feeds ?e ?d) (not (up ?e))
                                                             (not (= ?e ?c))))
                            (probabilistic 1/5 (not (up ?d))))
                          (probabilistic 1/20 (not (up ?d)))))))))
