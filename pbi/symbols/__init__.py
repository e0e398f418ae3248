"""The relational data model (literals, states with derived symbols, NID rules, experiences, their
exact likelihood) and the abstraction of estimates into a relational state.
"""
