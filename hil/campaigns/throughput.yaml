# Throughput benchmark (docs/robustness.md): the same 6 runs with 1 and with 2 workers
#   make campaign CAMPAIGN=hil/campaigns/throughput.yaml WORKERS=1 CAMPAIGN_OUT=/tmp/tp1
#   make campaign CAMPAIGN=hil/campaigns/throughput.yaml WORKERS=2 CAMPAIGN_OUT=/tmp/tp2
name: throughput
description: push_back's pushes scaled 0.8x to 1.3x (6 short runs), for runs/hour
kind: grid
scenario: push_back
duration_s: 6.0
pass: {no_fall: true}
grid:
  push_scale: [0.8, 0.9, 1.0, 1.1, 1.2, 1.3]
