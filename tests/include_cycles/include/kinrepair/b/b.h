// Fixture: module b's public header.
#pragma once
