# A faults file for the lab site: r1 breaks down for a minute just after it enters the passage.
#   sa-rules shift lab --faults scenarios/examples/lab_breakdown.yaml --hours 1
#   sa-rules explain lab --robots 2 --faults scenarios/examples/lab_breakdown.yaml --time 32:100 --changes
faults:
  name: breakdown
  breakdowns:
    - {robot: r1, at_s: 33, for_s: 60}
