// Headless Debian chromium for the browser tests, through playwright-core: one set of flags (no
// sandbox, no network chatter, WebGL on the SwiftShader software renderer, as CI has no GPU).
import { mkdtempSync } from 'node:fs';
import { join } from 'node:path';
import { tmpdir } from 'node:os';

// A persistent context on a fresh profile folder; returns { browser, profile } (the caller removes
// the profile when done). `options`: more of playwright's context options (e.g. viewport).
export async function launchChromium(playwright, executablePath, options = {}) {
  const profile = mkdtempSync(join(tmpdir(), 'kr-chromium-'));
  const browser = await playwright.chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
    ...options,
  });
  return { browser, profile };
}
