"""The error threshold as a promise: measured max error / threshold and what the margin costs."""
