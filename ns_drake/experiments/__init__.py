"""The paper's experiments (and laxity) as one experiment description, built and run alike."""
