# Writes the text file IN as a C++ string constant rfdi::kDefaultsText into OUT.
file(READ ${IN} CONTENT)
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\nnamespace rfdi {\nextern const char* const kDefaultsText;\nconst char* const kDefaultsText = R\"pbtxt(${CONTENT})pbtxt\";\n}  // namespace rfdi\n")
