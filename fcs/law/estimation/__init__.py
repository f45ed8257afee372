"""State estimators of the flight computer (section VI and a filterpy UKF)."""
