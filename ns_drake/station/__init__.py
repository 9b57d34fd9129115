"""The station: the RX90B with its servo, the F/T sensor, the environment, ligaments, safety."""
