# Writes the text file IN as a C++ string constant rfdi::NAME (default kDefaultsText) into OUT.
if(NOT DEFINED NAME)
  set(NAME kDefaultsText)
endif()
file(READ ${IN} CONTENT)
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\nnamespace rfdi {\nextern const char* const ${NAME};\nconst char* const ${NAME} = R\"rfdi_text(${CONTENT})rfdi_text\";\n}  // namespace rfdi\n")
