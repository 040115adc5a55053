"""A run's folder: results.csv and summary.json, the metrics, report.html."""
