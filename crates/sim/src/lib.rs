//! telerehab-sim (being built).
