"""fcs/runtime/process"""
