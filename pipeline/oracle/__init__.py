"""The feasibility oracle f: constraints of a walked step (joint limits, collision, ZMP), parallel evaluation."""
