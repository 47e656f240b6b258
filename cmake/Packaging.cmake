# Install rules (FHS, GNUInstallDirs) and the Debian package (CPack DEB) of ankled. The package
# is made from this build tree: `cmake --build build --target package` (scripts/package.sh),
# never a second build. packaging/ holds the maintainer scripts, changelog and copyright;
# docs/install.md says what goes where and why.

# The programs a device runs: the daemon, the planner (commissioning, plan checks) and the DDS
# logger (the hospital link's check); and the clinic's records service (docs/clinic.md), whose
# unit is installed but enabled only on the records host. ankle-sim, the benchmarks and the
# test peers are development tools, not shipped.
install(TARGETS ankled ankle-plan ankle-dds-logger ankle-records
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The upgrade test's older package (scripts/package.sh --previous-schema): the same tree with
# the store's schema one version older, ankled-previous-schema installed as ankled.
install(CODE "
  if(DEFINED ENV{ANKLE_PACKAGE_PREVIOUS_SCHEMA})
    set(installed \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/ankled\")
    file(COPY_FILE \"$<TARGET_FILE:ankled-previous-schema>\" \"\${installed}\")
    file(CHMOD \"\${installed}\" FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE
         GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    if(CMAKE_INSTALL_DO_STRIP)
      execute_process(COMMAND \"${CMAKE_STRIP}\" \"\${installed}\")
    endif()
  endif()")

set(ankle_datadir ${CMAKE_INSTALL_DATADIR}/ankled)  # config::shipped_files_dir() finds it
install(DIRECTORY web/ DESTINATION ${ankle_datadir}/web PATTERN README.md EXCLUDE)
install(FILES idl/ankle_rehab.idl idl/ankle_dds_profiles.xml idl/cyclonedds_loopback.xml
              idl/cyclonedds_network.xml
        DESTINATION ${ankle_datadir}/idl)
# The API's contract for clients (ankled serves the same document, compiled in, at
# /api/v1/openapi.json).
install(FILES docs/openapi.json docs/ws-schema.json DESTINATION ${ankle_datadir})

# The configuration file: every setting with its default and comment, as this build's ankled
# prints it, so the file cannot drift from the parser.
set(ankle_pkg ${CMAKE_BINARY_DIR}/packaging)
add_custom_command(
  OUTPUT ${ankle_pkg}/ankled.toml
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ankle_pkg}
  COMMAND ankled --print-default-config > ${ankle_pkg}/ankled.toml
  DEPENDS ankled
  COMMENT "ankled.toml: ankled --print-default-config"
  VERBATIM)

# Manual pages from each program's --help (lintian wants one per program in /usr/bin).
find_program(HELP2MAN help2man)
set(ankle_man_pages)
foreach(prog ankled ankle-plan ankle-dds-logger ankle-records)
  if(HELP2MAN)
    add_custom_command(
      OUTPUT ${ankle_pkg}/${prog}.1.gz
      COMMAND ${CMAKE_COMMAND} -E make_directory ${ankle_pkg}
      COMMAND ${HELP2MAN} --no-info --no-discard-stderr --version-string=${PROJECT_VERSION}
              --name=${prog} --output=${ankle_pkg}/${prog}.1 $<TARGET_FILE:${prog}>
      COMMAND gzip -9nf ${ankle_pkg}/${prog}.1
      DEPENDS ${prog}
      COMMENT "${prog}.1: help2man"
      VERBATIM)
    list(APPEND ankle_man_pages ${ankle_pkg}/${prog}.1.gz)
  endif()
endforeach()
install(FILES ${ankle_man_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

# Debian's changelog and copyright, compressed as policy asks (gzip -9n: no name, no time).
add_custom_command(
  OUTPUT ${ankle_pkg}/changelog.Debian.gz
  COMMAND gzip -9nc ${PROJECT_SOURCE_DIR}/packaging/changelog > ${ankle_pkg}/changelog.Debian.gz
  DEPENDS ${PROJECT_SOURCE_DIR}/packaging/changelog
  VERBATIM)
add_custom_target(ankle_package_files ALL
  DEPENDS ${ankle_pkg}/ankled.toml ${ankle_pkg}/changelog.Debian.gz ${ankle_man_pages})
install(FILES ${ankle_pkg}/changelog.Debian.gz packaging/copyright
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/ankled)
# Lintian's overrides, each with its reason (packaging/lintian-overrides).
install(FILES packaging/lintian-overrides DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides
        RENAME ankled)

# Absolute paths, whatever the prefix: the conffile the unit names, and the unit where bookworm's
# systemd looks for a package's units.
install(FILES ${ankle_pkg}/ankled.toml DESTINATION /etc/ankled)
install(FILES tools/ankled.service DESTINATION /lib/systemd/system)
install(FILES packaging/ankle-records.toml DESTINATION /etc/ankle-records)
install(FILES server/clinic/ankle-records.service DESTINATION /lib/systemd/system)

# The .deb. Its version is Debian's: the project's, revision 1 (a non-native package, so the
# changelog is changelog.Debian.gz). scripts/package.sh can give another (the upgrade test's
# older version) with cpack -R.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ankled)
set(CPACK_PACKAGE_VENDOR "ankled project")
set(CPACK_PACKAGE_CONTACT "ankled maintainers <ankled@example.org>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "device server for a parallel ankle rehabilitation robot")
# Debian's control file: lines under 80 characters.
set(CPACK_PACKAGE_DESCRIPTION
    "ankled drives a 3-UPRU/S parallel ankle rehabilitation robot (three CiA 402\n\
linear actuators with load cells on CAN) through its real-time control loop\n\
and independent safety supervisor. It serves the therapist's tablet UI and a\n\
REST and WebSocket API, keeps patients and sessions in SQLite, and publishes\n\
DDS topics for hospital systems. Without a CAN bus configured it runs a\n\
built-in simulated device. ankle-records, the clinic records service, writes\n\
every robot's records from DDS into PostgreSQL (its unit is not enabled).")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS postgresql)
set(CPACK_PACKAGE_DIRECTORY ${CMAKE_BINARY_DIR})
# A Debian package lives in /usr, whatever this tree's CMAKE_INSTALL_PREFIX (/usr/local by
# default, for `cmake --install`); DESTDIR staging, since the conffile and the unit are absolute.
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)  # the packaged copies only: the build tree keeps its debug info
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/packaging/postinst ${PROJECT_SOURCE_DIR}/packaging/prerm
    ${PROJECT_SOURCE_DIR}/packaging/postrm ${PROJECT_SOURCE_DIR}/packaging/conffiles)
include(CPack)
