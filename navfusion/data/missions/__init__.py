"""Example missions shipped with navfusion (paper, corridor, obstacles, office)."""
