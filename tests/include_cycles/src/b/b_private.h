// Fixture: a private header of module b includes module a back (the cycle).
#pragma once
#include "kinrepair/a/a.h"
