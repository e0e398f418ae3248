; An exploding blocks world for pbi, written from the documented semantics of the domain of the
; 2008 probabilistic planning competition: a hand moves blocks; every block may detonate once
; when it is put down. A block detonating on the table destroys the table (nothing can be put
; down any more); one detonating on a block destroys that block (nothing can be stacked on it).
(define (domain exploding-blocks)
  (:requirements :typing :conditional-effects :probabilistic-effects :equality
                 :negative-preconditions)
  (:types block)
  (:predicates (on ?upper - block ?lower - block) (on-table ?b - block) (clear ?b - block)
               (holding ?b - block) (emptyhand) (no-detonated ?b - block)
               (no-destroyed ?b - block) (no-destroyed-table))

  (:action pick-up
    :parameters (?top - block ?below - block)
    :precondition (and (emptyhand) (clear ?top) (on ?top ?below) (not (= ?top ?below)))
    :effect (and (holding ?top) (clear ?below) (not (emptyhand)) (not (clear ?top))
                 (not (on ?top ?below))))

  (:action pick-up-from-table
    :parameters (?b - block)
    :precondition (and (emptyhand) (clear ?b) (on-table ?b))
    :effect (and (holding ?b) (not (emptyhand)) (not (clear ?b)) (not (on-table ?b))))

  (:action put-down
    :parameters (?b - block)
    :precondition (and (holding ?b) (no-destroyed-table))
    :effect (and (emptyhand) (on-table ?b) (clear ?b) (not (holding ?b))
                 (probabilistic 2/5
                   (when (no-detonated ?b)
                     (and (not (no-destroyed-table)) (not (no-detonated ?b)))))))

  (:action put-on-block
    :parameters (?b - block ?target - block)
    :precondition (and (holding ?b) (clear ?target) (no-destroyed ?target)
                       (not (= ?b ?target)))
    :effect (and (emptyhand) (on ?b ?target) (clear ?b) (not (holding ?b))
                 (not (clear ?target))
                 (probabilistic 1/10
                   (when (no-detonated ?b)
                     (and (not (no-destroyed ?target)) (not (no-detonated ?b))))))))
