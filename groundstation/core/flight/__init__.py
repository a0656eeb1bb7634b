"""The flight core: pure numpy with a leading batch axis, numbers in and numbers out.

N = 1 flies the live vehicle behind the link; N = 1000 flies campaigns against the simulated plant.
It imports neither the plant nor any I/O library.
"""
