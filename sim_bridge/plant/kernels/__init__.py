"""Compiled kernels of the plant (numba): the RK4 step with the servo states and the sensor model.

sim_bridge.plant.kernels.plant_sim.CompiledPlantSim is the compiled plant (docs/kernels.md); importing
this package costs nothing: numba and the kernels load with sim_bridge.plant.kernels.kset.warm_up().
"""
