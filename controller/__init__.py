"""The bio-inspired gait controller, foot contact and closed-loop simulation."""
