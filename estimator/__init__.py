"""Host reference estimation: strapdown integration now; the GTSAM smoother,
metrics (RMSE, NEES) and the EKF-vs-smoother benchmark follow (ROADMAP)."""
