"""The project's MAVLink dialect definition (hsv.xml); generated into Python by fcs.icd.dialect_loader."""
