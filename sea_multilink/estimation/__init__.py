"""Link-side state and external torque estimation (section 3 of the paper)."""
