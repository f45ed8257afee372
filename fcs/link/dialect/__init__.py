"""The project's MAVLink dialect definition (hsv.xml); generated into Python by fcs.link.dialect_loader."""
