"""fcs/law"""
