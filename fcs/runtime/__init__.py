"""fcs/runtime"""
