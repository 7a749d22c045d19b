"""Direct-collocation co-optimization of the gait controller."""
