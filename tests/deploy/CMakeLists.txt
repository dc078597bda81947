# deploy/ (Prometheus scrape configuration, alert rules, Grafana dashboard) against Debian's
# prometheus and two real glintd; skipped, saying why, without prometheus, curl or node.
if(TARGET glintd)
  add_test(NAME deploy.monitoring
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/monitoring_test.sh $<TARGET_FILE:glintd> ${PROJECT_SOURCE_DIR})
  set_tests_properties(deploy.monitoring PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 240)
endif()
