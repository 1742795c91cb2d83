"""Cart + double pendulum with LuGre friction (Tar, Rudas et al., sections 3-4)."""
