# A faults file for a shift: the coordinator sees each robot's reports 0.3 s late, and
# loses one in ten.
#   sa-rules shift warehouse --rules situation_aware --hours 8 --robots 8 --seeds 5 \
#       --faults scenarios/examples/warehouse_late300.yaml
faults:
  name: late300
  latency_s: 0.3
  dropout: 0.1
