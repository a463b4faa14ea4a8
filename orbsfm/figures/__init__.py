"""The paper's figures: trajectories (Fig. 6) and attention overlays (Figs. 4 and 5)."""
