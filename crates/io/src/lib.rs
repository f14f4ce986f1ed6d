//! telerehab-io (being built).
