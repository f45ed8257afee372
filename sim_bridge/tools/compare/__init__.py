"""sim_bridge/tools/compare"""
