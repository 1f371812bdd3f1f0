import type { ReactNode } from "react";

export interface TableRow {
  key: string;
  cells: ReactNode[];
}

/**
 * A plain table: a header row of column names, then one row per item. It scrolls sideways in its own box, so a
 * wide table never widens the page on a phone; the box takes the keyboard's focus so that it can be scrolled.
 */
export function DataTable({ columns, rows, caption, testId }: { columns: string[]; rows: TableRow[]; caption?: string; testId?: string }) {
  return (
    <div className="table-scroll" role="region" aria-label={caption ?? `table of ${columns.join(", ")}`} tabIndex={0}>
      <table data-testid={testId}>
        {caption ? <caption className="visually-hidden">{caption}</caption> : null}
        <thead>
          <tr>
            {columns.map((column) => (
              <th scope="col" key={column}>
                {column}
              </th>
            ))}
          </tr>
        </thead>
        <tbody>
          {rows.map((row) => (
            <tr key={row.key}>
              {row.cells.map((cell, i) => (
                <td key={columns[i] ?? i}>{cell}</td>
              ))}
            </tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}
