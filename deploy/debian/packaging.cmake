# Debian packages (`make package`; docs/operations.md, "Debian packages"): emotion-server (with
# its units, the nightly backup and the trial certificate script), emotion-web, emotion-agent
# with emotion-client (the udev rule, the desktop entry, the user unit), and emotionctl. Their
# dependencies are Debian's own libraries, found by dpkg-shlibdeps. The systemd units are the
# clinic's (deploy/clinic/), with the programs where a package puts them.
include(GNUInstallDirs)
set(EMOTION_DEBIAN ${PROJECT_SOURCE_DIR}/deploy/debian)
set(EMOTION_UNITS ${PROJECT_BINARY_DIR}/debian-units)

# A unit of deploy/`folder` with /usr/local/... replaced by the package's paths.
function(emotion_package_unit folder name component destination)
  file(READ ${PROJECT_SOURCE_DIR}/deploy/${folder}/${name} text)
  string(REPLACE "/usr/local/bin/" "/usr/bin/" text "${text}")
  string(REPLACE "/usr/local/lib/emotion/" "/usr/lib/emotion/" text "${text}")
  string(REPLACE "%h/.local/bin/" "/usr/bin/" text "${text}")
  file(WRITE ${EMOTION_UNITS}/${folder}/${name} "${text}")
  install(FILES ${EMOTION_UNITS}/${folder}/${name} DESTINATION ${destination} COMPONENT ${component})
endfunction()

if(EMOTION_BUILD_SERVER)
  install(TARGETS emotion-server RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT server)
  install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/clinic/emotion-backup.sh
                   ${PROJECT_SOURCE_DIR}/deploy/clinic/make-trial-cert.sh
          DESTINATION lib/emotion COMPONENT server)
  foreach(unit emotion-server.service emotion-backup.service emotion-backup.timer)
    emotion_package_unit(clinic ${unit} server lib/systemd/system)
  endforeach()
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/clinic/server.conf DESTINATION /etc/emotion
          COMPONENT server)
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/clinic/logrotate.conf DESTINATION /etc/logrotate.d
          RENAME emotion COMPONENT server)
endif()
if(EMOTION_BUILD_WEB)
  install(TARGETS emotion-web RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT web)
  emotion_package_unit(clinic emotion-web.service web lib/systemd/system)
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/clinic/web.conf DESTINATION /etc/emotion
          COMPONENT web)
endif()
if(EMOTION_BUILD_AGENT)
  install(TARGETS emotion-agent RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT agent)
  install(FILES ${PROJECT_SOURCE_DIR}/deploy/home/60-emotion-xsens.rules
          DESTINATION lib/udev/rules.d COMPONENT agent)
  emotion_package_unit(home emotion-agent.service agent lib/systemd/user)
  if(EMOTION_BUILD_CLIENT)
    install(TARGETS emotion-client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT agent)
    install(FILES ${PROJECT_SOURCE_DIR}/deploy/home/emotion-client.desktop
            DESTINATION share/applications COMPONENT agent)
    # The home reminder (docs/programme.md, "Reminders"); a user enables its timer.
    foreach(unit emotion-reminder.service emotion-reminder.timer)
      emotion_package_unit(home ${unit} agent lib/systemd/user)
    endforeach()
  endif()
endif()
install(TARGETS emotionctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ctl)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_VENDOR "E-Motion")
set(CPACK_PACKAGE_CONTACT "E-Motion developers <emotion@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Sensor-based movement training")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://localhost/emotion")

set(CPACK_DEBIAN_SERVER_PACKAGE_NAME emotion-server)
set(CPACK_COMPONENT_SERVER_DESCRIPTION
    "E-Motion session server: accounts, routines, live gated sessions and feedback")
set(CPACK_DEBIAN_SERVER_PACKAGE_DEPENDS "adduser, openssl, sqlite3, tzdata")
set(CPACK_DEBIAN_SERVER_PACKAGE_CONTROL_EXTRA
    "${EMOTION_DEBIAN}/server/postinst;${EMOTION_DEBIAN}/server/prerm;${EMOTION_DEBIAN}/server/postrm;${EMOTION_DEBIAN}/server/conffiles")
set(CPACK_DEBIAN_SERVER_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

set(CPACK_DEBIAN_WEB_PACKAGE_NAME emotion-web)
set(CPACK_COMPONENT_WEB_DESCRIPTION "E-Motion therapists' web portal")
set(CPACK_DEBIAN_WEB_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_WEB_PACKAGE_RECOMMENDS "emotion-server")
set(CPACK_DEBIAN_WEB_PACKAGE_CONTROL_EXTRA
    "${EMOTION_DEBIAN}/web/postinst;${EMOTION_DEBIAN}/web/prerm;${EMOTION_DEBIAN}/web/conffiles")
set(CPACK_DEBIAN_WEB_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

set(CPACK_DEBIAN_AGENT_PACKAGE_NAME emotion-agent)
set(CPACK_COMPONENT_AGENT_DESCRIPTION
    "E-Motion capture agent (Xsens, SlimeVR, simulator, replay) and the rendering client")
# The client's text and speech: the font it loads by path, espeak-ng's voices.
# emotionctl: the reminder's user unit runs its reminder check.
set(CPACK_DEBIAN_AGENT_PACKAGE_DEPENDS "fonts-dejavu-core, espeak-ng-data, emotionctl")
set(CPACK_DEBIAN_AGENT_PACKAGE_CONTROL_EXTRA "${EMOTION_DEBIAN}/agent/postinst")
set(CPACK_DEBIAN_AGENT_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

set(CPACK_DEBIAN_CTL_PACKAGE_NAME emotionctl)
set(CPACK_COMPONENT_CTL_DESCRIPTION "E-Motion command line: accounts, sessions, reports, takes")

set(CPACK_COMPONENTS_ALL ctl)
if(EMOTION_BUILD_SERVER)
  list(APPEND CPACK_COMPONENTS_ALL server)
endif()
if(EMOTION_BUILD_WEB)
  list(APPEND CPACK_COMPONENTS_ALL web)
endif()
if(EMOTION_BUILD_AGENT)
  list(APPEND CPACK_COMPONENTS_ALL agent)
endif()
include(CPack)
