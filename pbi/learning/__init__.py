"""Learning NID rules from experience (Pasula, Zettlemoyer and Kaelbling, JAIR 2007) and collecting
experiences in simulation.
"""
