"""sim_bridge/tools"""
