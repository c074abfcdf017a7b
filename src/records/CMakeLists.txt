# Trial records: their types, the JSON schema the trials write, the JSONL reader that `experiment`
# (resume) and `report` share, and the report. Depends on core only, so that reading results never
# links the simulator.
nbvgrasp_add_module(records
  SOURCES
    grasp_outcome.cpp
    report.cpp
    results_file.cpp
    trial_record.cpp
  DEPS nbvgrasp_core nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv_core opencv_imgcodecs opencv_imgproc)
