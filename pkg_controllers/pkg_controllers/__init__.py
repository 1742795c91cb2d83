"""Slotine-Li and FPT/SVD adaptive controllers (Tar, Rudas et al., sections 2 and 4)."""
