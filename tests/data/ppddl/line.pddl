; A line of 12 rooms walked one room a move (a move fails 1 time in 10): the goal lies
; 11 moves away, far beyond a planning horizon of 2.
(define (domain line)
  (:requirements :typing :probabilistic-effects)
  (:types room)
  (:predicates (at ?r - room) (next ?a ?b - room))
  (:action walk
    :parameters (?from ?to - room)
    :precondition (and (at ?from) (next ?from ?to))
    :effect (probabilistic 9/10 (and (not (at ?from)) (at ?to)))))

(define (problem line-p)
  (:domain line)
  (:objects r1 r2 r3 r4 r5 r6 r7 r8 r9 r10 r11 r12 - room)
  (:init (at r1) (next r1 r2) (next r2 r1) (next r2 r3) (next r3 r2) (next r3 r4) (next r4 r3) (next r4 r5) (next r5 r4) (next r5 r6) (next r6 r5) (next r6 r7) (next r7 r6) (next r7 r8) (next r8 r7) (next r8 r9) (next r9 r8) (next r9 r10) (next r10 r9) (next r10 r11) (next r11 r10) (next r11 r12) (next r12 r11))
  (:goal (at r12)))
