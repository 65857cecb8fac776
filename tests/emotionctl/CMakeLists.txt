add_test(NAME emotionctl_placeholder COMMAND $<TARGET_FILE:emotionctl>)
