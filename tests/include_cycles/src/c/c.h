// Fixture: module c includes a private header of b (no cycle through c).
#pragma once
#include "b/b_private.h"
