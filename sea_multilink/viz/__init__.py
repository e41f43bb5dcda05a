"""Seeing the results: the paper's figures, the run report, and the meshcat viewer."""
