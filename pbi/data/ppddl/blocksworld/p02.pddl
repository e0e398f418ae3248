; A probabilistic blocks world in the style of the 2008 competition's: a gripper picks up and
; puts down single blocks, or a two-block tower at once. Picking a block off another succeeds
; with probability 3/4 (else the block drops onto the table); picking a block off the table
; succeeds with 3/4 (else nothing happens); putting a block on another succeeds with 3/4 (else
; it lands on the table). Towers are hard to move: picking one up works 1 time in 10, setting
; one on a block 1 in 10 (else the lower block lands on the table with the top one on it).
(define (domain prob-blocks)
  (:requirements :typing :equality :probabilistic-effects :conditional-effects :rewards)
  (:types block)
  (:predicates (holding ?b - block) (hand-free) (on-table ?b - block)
               (on ?top - block ?below - block) (clear ?b - block))

  (:action pick-up
    :parameters (?b ?from - block)
    :precondition (and (hand-free) (clear ?b) (on ?b ?from))
    :effect (and (not (on ?b ?from)) (clear ?from)
                 (probabilistic 3/4 (and (holding ?b) (not (hand-free)) (not (clear ?b)))
                                1/4 (on-table ?b))))

  (:action pick-up-from-table
    :parameters (?b - block)
    :precondition (and (hand-free) (clear ?b) (on-table ?b))
    :effect (probabilistic 3/4 (and (holding ?b) (not (hand-free)) (not (on-table ?b))
                                    (not (clear ?b)))))

  (:action put-on
    :parameters (?b ?to - block)
    :precondition (and (holding ?b) (clear ?to) (not (= ?b ?to)))
    :effect (and (not (holding ?b)) (hand-free) (clear ?b)
                 (probabilistic 3/4 (and (on ?b ?to) (not (clear ?to)))
                                1/4 (on-table ?b))))

  (:action put-down
    :parameters (?b - block)
    :precondition (holding ?b)
    :effect (and (not (holding ?b)) (hand-free) (clear ?b) (on-table ?b)))

  (:action pick-up-tower
    :parameters (?top ?mid ?from - block)
    :precondition (and (hand-free) (clear ?top) (on ?top ?mid) (on ?mid ?from))
    :effect (probabilistic 1/10 (and (holding ?mid) (not (hand-free)) (not (on ?mid ?from))
                                     (clear ?from))))

  (:action put-tower-on
    :parameters (?top ?mid ?to - block)
    :precondition (and (holding ?mid) (on ?top ?mid) (clear ?to) (not (= ?to ?top))
                       (not (= ?to ?mid)))
    :effect (and (not (holding ?mid)) (hand-free)
                 (probabilistic 1/10 (and (on ?mid ?to) (not (clear ?to)))
                                9/10 (on-table ?mid))))

  (:action put-tower-down
    :parameters (?top ?mid - block)
    :precondition (and (holding ?mid) (on ?top ?mid))
    :effect (and (not (holding ?mid)) (hand-free) (on-table ?mid))))

; p02: five blocks in two towers (b2 on b5 on b1, b4 on b3); reverse them into one tower
; b1 on b4 on b3 on b2 on b5.
(define (problem prob-blocks-p02)
  (:domain prob-blocks)
  (:objects b1 b2 b3 b4 b5 - block)
  (:init (hand-free) (on-table b1) (on b5 b1) (on b2 b5) (on-table b3) (on b4 b3)
         (clear b2) (clear b4))
  (:goal (and (hand-free) (on b1 b4) (on b4 b3) (on b3 b2) (on b2 b5) (on-table b5)))
  (:goal-reward 1)
  (:metric maximize (reward)))
