# Prometheus scraping glintd rigs, with Glint's alert rules. Copy this folder to the
# monitoring host (e.g. /etc/prometheus/glint/) and start
#   prometheus --config.file=/etc/prometheus/glint/prometheus.yml
# Rigs are listed in rigs/*.yml (file service discovery: add or remove a rig by editing a
# file, no restart). Checked by `promtool check config` in the test suite.
global:
  scrape_interval: 15s      # a photo every few seconds at most: 15 s resolves a session well
  evaluation_interval: 15s

rule_files:
  - glintd-alerts.yml

scrape_configs:
  - job_name: glintd
    metrics_path: /metrics
    # A daemon started with --read-requires-token needs a viewer token for /metrics:
    # authorization:
    #   credentials_file: /etc/prometheus/glint/viewer-token
    file_sd_configs:
      - files: [rigs/*.yml]
        refresh_interval: 1m
