import { useState } from "react";
import { authorizedFetch } from "../api/client";

/** A download that sends the API key (a plain link cannot): fetch, then save the blob under the service's name. */
export function DownloadButton({ url, label, fallbackName }: { url: string; label: string; fallbackName: string }) {
  const [error, setError] = useState<string | null>(null);
  async function download() {
    setError(null);
    try {
      const response = await authorizedFetch(url);
      const disposition = response.headers.get("Content-Disposition") ?? "";
      const name = /filename="([^"]+)"/.exec(disposition)?.[1] ?? fallbackName;
      const link = document.createElement("a");
      link.href = URL.createObjectURL(await response.blob());
      link.download = name;
      document.body.append(link);
      link.click();
      link.remove();
      setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
    } catch (caught) {
      setError(caught instanceof Error ? caught.message : String(caught));
    }
  }
  return (
    <>
      <button type="button" onClick={() => void download()}>
        {label}
      </button>
      {error ? (
        <span className="error" role="alert">
          {error}
        </span>
      ) : null}
    </>
  );
}
