"""sim_bridge/tools/bench"""
