"""Task variables and the multi-task controller of the paper's Eq. 8."""
