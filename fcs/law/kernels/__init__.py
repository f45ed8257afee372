"""Compiled kernels of the flight law (numba): the whole control cycle as one call, beside the reference.

fcs.law.kernels.flight_computer.CompiledFlightComputer is the compiled flight computer (docs/kernels.md);
importing this package costs nothing: numba and the kernels load with fcs.law.kernels.kset.warm_up().
"""
