export function UploadPage() { return <p>Coming.</p>; }
