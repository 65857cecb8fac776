# Deployment scripts, run against the real programs.
add_test(NAME "deploy: online backup and the documented restore"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/backup_restore_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} sqlite)
set_tests_properties("deploy: online backup and the documented restore" PROPERTIES TIMEOUT 120)
# On a PostgreSQL cluster of its own (tests/support/postgres.sh; skipped without postgresql-15).
add_test(NAME "deploy: pg_dump and the documented pg_restore into a new database"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/backup_restore_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} postgresql)
set_tests_properties("deploy: pg_dump and the documented pg_restore into a new database"
                     PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77)
add_test(NAME "deploy: trial TLS certificates verify against their CA"
         COMMAND bash -c "d=$(mktemp -d) && ${PROJECT_SOURCE_DIR}/deploy/clinic/make-trial-cert.sh $d clinic.example >/dev/null && openssl verify -CAfile $d/ca.crt $d/server.crt && test $(stat -c %a $d/server.key) = 600; r=$?; rm -rf $d; exit $r")
add_test(NAME "deploy: the alert rules and the dashboard name only metrics the programs export"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/monitoring_test.py ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties("deploy: the alert rules and the dashboard name only metrics the programs export"
                     PROPERTIES TIMEOUT 120)
# As root only, on a machine without E-Motion installed (else skipped): installs the packages,
# serves, upgrades and purges them. Not from a sanitizer tree: its programs are no one's package.
if(NOT EMOTION_SANITIZE)
  add_test(NAME "deploy: the Debian packages install, serve, upgrade and purge"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties("deploy: the Debian packages install, serve, upgrade and purge"
                       PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()
# The home install's user units as systemd reads them, the reminder's timer among them.
add_test(NAME "deploy: the home units verify, and the reminder checks every quarter of an hour"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/home_units_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties("deploy: the home units verify, and the reminder checks every quarter of an hour"
                     PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)
