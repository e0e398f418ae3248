"""The agent loop: perceive, abstract, plan, act, perceive again, replan."""
