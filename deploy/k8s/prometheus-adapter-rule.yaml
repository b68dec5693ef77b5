# prometheus-adapter rule (its Helm chart's `rules.custom`) that serves marrt_sessions_active
# per pod in the custom metrics API, for hpa.yaml. Prometheus scrapes the pods by their
# prometheus.io annotations (deployment.yaml).
rules:
  custom:
    - seriesQuery: 'marrt_sessions_active{namespace!="",pod!=""}'
      resources:
        overrides:
          namespace: {resource: namespace}
          pod: {resource: pod}
      name:
        matches: marrt_sessions_active
        as: marrt_sessions_active
      metricsQuery: 'max(<<.Series>>{<<.LabelMatchers>>}) by (<<.GroupBy>>)'
