"""Benchmarks behind ``pbi bench NAME --json``: one module per name, each with ``run(args) ->
dict``.
"""
