// The API key lives in session storage: it survives reloads of this tab and is gone when the tab closes.
const KEY_NAME = "worksite.apiKey";

export function storedKey(): string | null {
  return sessionStorage.getItem(KEY_NAME);
}

export function storeKey(key: string): void {
  sessionStorage.setItem(KEY_NAME, key);
}

export function forgetKey(): void {
  sessionStorage.removeItem(KEY_NAME);
}
