"""Benchmarks for `hot bench`; one module each, with register(subparsers)."""
