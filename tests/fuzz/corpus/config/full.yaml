max-sessions: 8
idle_timeout_s: 12.5
ingest-allow: rtsp,file
session_defaults:
  tracker: {max_features: 321, detector: FEATURE_DETECTOR_FAST}
  estimator: {scheme: ROBUST_SCHEME_RANSAC, inlier_threshold_px: 0.75, block_sizes: [100, 50]}
  seed: 7
