"""Figures, one module per chapter; every figure is drawn from files a stage wrote."""
