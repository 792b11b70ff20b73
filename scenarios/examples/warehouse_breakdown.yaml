# A faults file for a shift: r1 breaks down for ten minutes (in seed 0 it has just entered
# crossing x3c then).
#   sa-rules shift warehouse --rules situation_aware --hours 1 --robots 8 --seeds 5 \
#       --faults scenarios/examples/warehouse_breakdown.yaml
faults:
  name: breakdown
  breakdowns:
    - {robot: r1, at_s: 1214, for_s: 600}
