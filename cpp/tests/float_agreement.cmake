# ctest driver: the float build's Scenario 1 trajectory against the double build's.
# -D DUMP_F64=... -D DUMP_F32=... -D COMPARE=... -D WORK_DIR=... -D POS_TOL=... -D ATT_TOL=...
foreach(exe DUMP_F64 DUMP_F32)
  execute_process(COMMAND ${${exe}} OUTPUT_FILE ${WORK_DIR}/${exe}.txt RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${${exe}} failed (${rc})")
  endif()
endforeach()
execute_process(COMMAND ${COMPARE} ${WORK_DIR}/DUMP_F64.txt ${WORK_DIR}/DUMP_F32.txt ${POS_TOL} ${ATT_TOL}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "float and double trajectories disagree beyond the tolerance")
endif()
