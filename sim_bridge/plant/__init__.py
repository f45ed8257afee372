"""sim_bridge/plant"""
