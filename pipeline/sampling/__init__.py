"""Sampling the step space: uniform runs, the adaptive box tree and its refinement runs, their files."""
