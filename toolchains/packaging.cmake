# packaging (CPack)
