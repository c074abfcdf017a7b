detector:
  name: 'files: "x" #1'
planner:
  policy: '~'
grasp:
  detector: "tab\there"
