// The surface names a LandXML file holds, read in the browser so the wizard can ask which one before uploading.

/** Names of the <Surface> elements, in file order (unnamed ones as the service names them: "surface N"). */
export function landXmlSurfaceNames(text: string): string[] {
  const names: string[] = [];
  const pattern = /<Surface\b([^>]*)>/g;
  for (let match = pattern.exec(text); match !== null; match = pattern.exec(text)) {
    const name = /\bname\s*=\s*("([^"]*)"|'([^']*)')/.exec(match[1]);
    names.push(name ? (name[2] ?? name[3]) : `surface ${names.length + 1}`);
  }
  return names;
}
