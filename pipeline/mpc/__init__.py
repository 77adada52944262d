"""The walking LMPC (paper section III), the PLDP solver and the solver benchmark on recorded walks."""
